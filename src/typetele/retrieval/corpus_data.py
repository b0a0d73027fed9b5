"""What the command corpus is made of: everyday objects by shape class, the types that serve
each class per kind of action, the verbs of each action, and the words around them.

Types are written by short codes (:data:`CODES`). A class lists its ``objects``
(comma-separated), the types that ``hold`` it, and per action group (``use``, ``press``,
``open``...) the types that do that action on it; an action a class does not list uses
its ``hold`` types. The library's own object categories and purposes join these at
generation time (:mod:`typetele.retrieval.corpus`).
"""

from __future__ import annotations

CODES = {
    "PS": "power_sphere_grasp",
    "PRS": "precision_sphere_grasp",
    "TC": "thick_cylinder_grasp",
    "CH": "curved_handle_grasp",
    "HK": "hook_grasp",
    "SDW": "small_diameter_wrap",
    "TFW": "three_finger_wrap_grasp",
    "LB": "three_finger_load_bearing_wrap",
    "TP": "tip_pinch",
    "TRI": "tripod_pinch",
    "LAT": "lateral_pinch",
    "WT": "writing_tripod",
    "SOFT": "soft_object_grasp",
    "DISK": "power_disk_grasp",
    "DUAL": "dual_object_grasp",
    "WIDE": "wide_span_grasp",
    "SCI": "scissors_grasp",
    "TRIG": "trigger_grasp",
    "PUMP": "pump_press_grasp",
    "CLAMP": "finger_clamp",
    "POKE": "index_poke",
    "PALM": "flat_palm_press",
    "HPULL": "hook_pull",
    "SWEEP": "edge_sweep",
    "SUP": "palm_up_support",
    "SQZ": "bimanual_squeeze",
    "HLIFT": "bimanual_handle_lift",
    "TWIST": "hold_and_twist",
    "STAB": "stabilize_and_operate",
    "HOV": "handover",
}

# class: objects, hold types, optional actions {group: types}, use verbs and their targets, parts
CLASSES: dict[str, dict[str, str]] = {
    "ball": {
        "objects": "orange, apple, peach, pear, baseball, softball, grapefruit, pomegranate, onion, potato, "
        "tomato, snow globe, cricket ball, bocce ball, stress ball, ball, mandarin, nectarine, avocado, "
        "rubber ball, handball, turnip, beetroot, coconut, bun of garlic, melon",
        "hold": "PS PRS",
        "actions": "throw: PS PRS; roll: PS PRS; squeeze: PS",
    },
    "small_round": {
        "objects": "grape, cherry, olive, walnut, hazelnut, pearl, pea, raspberry, strawberry, ping pong ball, "
        "golf ball, bouncy ball, cherry tomato, gumball, egg, kiwi, quail egg, truffle, chocolate, bonbon, "
        "meatball, lychee, plum, apricot, radish, clementine",
        "hold": "PRS TRI",
        "actions": "throw: PRS TRI PS; squeeze: PRS TRI",
    },
    "tiny": {
        "objects": "needle, pin, coin, bead, seed, paper clip, pill, tiny screw, thumbtack, earring, grain of rice, "
        "staple, sequin, sewing button, washer, rivet, tack, splinter, contact lens, guitar pick, sim card, "
        "watch battery, safety pin, hairpin, bobby pin, stud, capsule, crumb of cheese, sesame seed, fuse",
        "hold": "TP TRI",
    },
    "small": {
        "objects": "dice, die, nut, screw, chess piece, small toy, candy, berry, almond, lego brick, eraser, "
        "thimble, cork, pebble, acorn, peanut, domino, game piece, ring, key fob, rubber band, sugar lump, "
        "toy car, figurine, tea light, cufflink, shell, button battery, spice cube, chestnut, caramel",
        "hold": "TRI TP PRS",
    },
    "cylinder": {
        "objects": "bottle, water bottle, can, soda can, beer can, glass, tumbler, jar, vase, flashlight, cup, "
        "paper cup, coffee can, canister, tube of chips, baby bottle, milk carton, juice box, yogurt cup, "
        "protein shaker, pill bottle, spice jar, honey jar, peanut butter jar, smoothie cup, energy drink, "
        "soup can, tin can, glass of water, cup of tea, travel cup, carton of milk, cucumber, bottle of soda, "
        "jar of jam, jar of sauce, cocktail shaker, water glass, sports bottle, bottle of juice, can of beans, "
        "tennis ball tube, cup of juice, wine glass, shot glass, bottle of water, plastic bottle, torch",
        "hold": "TC",
        "actions": "squeeze: TC SOFT; open: TWIST DISK; pour: TC",
        "parts": "body, side, neck",
    },
    "loop_handle": {
        "objects": "mug, coffee mug, teapot, pitcher, jug, measuring cup, gravy boat, creamer, beer stein, "
        "cup with a handle, milk jug, water jug, syrup jug, tea kettle, kettle, watering can, espresso cup, "
        "pitcher of lemonade, jug of water, mug of cocoa",
        "hold": "CH",
        "actions": "pour: CH",
        "parts": "handle, loop, spout",
    },
    "bag": {
        "objects": "bag, shopping bag, grocery bag, handbag, purse, briefcase, suitcase, bucket, paint bucket, "
        "basket, tote bag, backpack, gym bag, lunch box, toolbox, picnic basket, birdcage, trash bag, "
        "paper bag, carrier bag, tool bag, cooler bag, watering bucket, ice bucket, laundry bag, "
        "basket of apples, bucket of water, bag of groceries",
        "hold": "HK CH",
        "parts": "handle, handles, strap, straps",
    },
    "rod": {
        "objects": "broom, mop, rake, shovel, stick, rod, bar, rail, cane, walking stick, baseball bat, "
        "hockey stick, golf club, fishing rod, curtain rod, pole, oar, plunger, baton, drumstick, "
        "badminton racket, squeegee, rolling pin, rope, handrail, broomstick, toy sword, magic wand, jump rope, "
        "leash, cable, garden hoe, snow shovel, ski pole, crutch, pool cue, bat, racket, selfie stick, "
        "flagpole, paint roller, lint roller, feather duster",
        "hold": "SDW TFW",
        "use_verbs": "sweep, swing, mop, rake, dig, push, roll, wave, dust",
        "use_targets": "the floor, the leaves, the ball, the dough, the snow, the garden, the shelf, the dust",
        "parts": "handle, shaft, grip",
    },
    "utensil": {
        "objects": "spoon, fork, knife, spatula, whisk, ladle, toothbrush, screwdriver, paintbrush, comb, "
        "butter knife, potato masher, vegetable peeler, pizza cutter, wooden spoon, soup spoon, teaspoon, "
        "corkscrew, scrub brush, dish brush, razor, nail file, chisel, trowel, scraper, putty knife, skewer, "
        "basting brush, pastry brush, serving spoon, meat fork, carving knife, paring knife, steak knife, "
        "cheese knife, salad fork, fish slice, egg beater, bottle opener, grater, spreader, letter opener, "
        "makeup brush, glue stick, soldering iron, pancake flipper, slotted spoon, tablespoon, ice pick, "
        "cake server, dessert fork, honey dipper, melon baller, allen key, spanner, hex key",
        "hold": "TFW SDW",
        "use_verbs": "stir, scoop, flip, spread, whisk, mix, beat, chop, slice, cut, brush, scrub, mash, peel, "
        "comb, shave, tighten, loosen, scrape, serve, spear, carve, dice, mince, grate, smooth",
        "use_targets": "the soup, the batter, the eggs, the pancake, the butter, the sauce, the onion, the carrot, "
        "the bread, the screw, the bolt, the potatoes, the hair, the teeth, the paint, the cheese, the pan, "
        "the meat, the rice, the salad, the cream, the jam, the toast, the wall, the pot",
        "parts": "handle, grip",
    },
    "heavy_handle": {
        "objects": "frying pan, pan, saucepan, heavy kettle, hammer, mallet, axe, hatchet, crowbar, "
        "cast iron pan, griddle pan, grill pan, meat cleaver, sledgehammer, saute pan, fry pan, crepe pan, "
        "rubber mallet, heavy saucepan, pan of oil, milk pan, sauce pan, heavy watering can, wrecking bar",
        "hold": "LB SDW",
        "use_verbs": "hit, pound, chop, tilt, shake, flip, swing, pour",
        "use_targets": "the nail, the stake, the wood, the log, the pancake, the omelette, the sauce, the oil",
        "parts": "handle, long handle, grip",
    },
    "flat_thin": {
        "objects": "paper strip, card, credit card, ticket, banknote, bill, receipt, envelope, photo, "
        "photograph, postcard, business card, playing card, sheet of paper, label, bookmark, coupon, "
        "postage stamp, leaf, boarding pass, id card, thin ruler, sheet, page, paper, dollar bill, gift card, "
        "index card, train ticket, cheque, tissue paper, foil sheet, name tag, sticky note, strip of tape, "
        "flyer, leaflet, map, menu, wrapper, lottery ticket, recipe card, birthday card, ruler",
        "hold": "CLAMP LAT TP",
        "actions": "press: PALM; cut: CLAMP TP LAT STAB",
    },
    "key": {
        "objects": "key, car key, house key, door key, keycard, cracker, sd card, memory card, padlock key, "
        "locker key, bunch of keys, keys, hotel key card, spare key, bike key",
        "hold": "LAT",
        "use_verbs": "unlock, lock, turn, insert",
        "use_targets": "the door, the lock, the car, the drawer, the locker, the padlock",
        "actions": "use: LAT",
    },
    "stylus": {
        "objects": "pen, pencil, marker, chopstick, chopsticks, stylus, chalk, syringe, crayon, fountain pen, "
        "ballpoint pen, quill, eyeliner, dart, calligraphy brush, whiteboard marker, "
        "colored pencil, mechanical pencil, permanent marker, sharpie, gel pen, charcoal stick, laser pointer, "
        "thermometer, paint brush, artist brush, fine brush, lip liner, eyebrow pencil, straw",
        "hold": "WT",
        "use_verbs": "write, draw, sign, mark, sketch, color, trace, circle, label, note, paint, point at",
        "use_targets": "a note, your name, a picture, the form, the line, the box, a map, the page, "
        "the whiteboard, the card, the drawing, a list, the address",
        "parts": "tip, shaft",
    },
    "soft": {
        "objects": "doll, plush toy, stuffed animal, towel, sponge, bread, cloth, pillow, bag of chips, clothes, "
        "shirt, t-shirt, sweater, jacket, hat, blanket, glove, dish towel, washcloth, tissue, paper towel, bun, "
        "croissant, loaf of bread, marshmallow, cushion, teddy bear, mitten, beanie, jeans, bath towel, "
        "face cloth, hoodie, dress, bib, diaper, bag of rice, bag of flour, plastic bag, sandwich, dumpling, "
        "handkerchief, apron, pillowcase, slipper, dishcloth, tea cloth, duster, bag of sweets, stuffed toy, "
        "plushie, bread roll, bagel, tortilla, hand towel, kitchen towel, dust cloth, wipe, bag of pasta",
        "hold": "SOFT",
        "actions": "squeeze: SOFT; wring: SOFT TWIST; press: PALM SOFT",
    },
    "disk": {
        "objects": "jar lid, plate, disc, frisbee, coaster, round lid, dial, cd, dvd, vinyl record, record, "
        "hockey puck, paper plate, pie tin, lid, cookie, biscuit, pancake, side plate, dinner plate, "
        "bottle cap, cap, pot lid, tin lid, drink lid, medal",
        "hold": "DISK LAT WIDE",
        "actions": "open: DISK PRS TRI; turn: DISK PRS TRI",
        "parts": "rim, edge, knob",
    },
    "wide_flat": {
        "objects": "book, board, tray, large box, picture frame, pizza box, box lid, large lid, magazine, "
        "folder, binder, tablet, baking sheet, whiteboard, mirror, poster, canvas, painting, textbook, "
        "photo album, cereal box, game board, placemat, tile, panel, sketchbook, dictionary, atlas, "
        "encyclopedia, serving board, notepad, box of chocolates, flat box, package, keyboard, cake box, "
        "board game, chopping board, bread board, cutting board, laptop, shelf, plank, sheet of glass, "
        "sign, menu board, cookbook, novel, comic book, diary, album",
        "hold": "WIDE SUP LAT",
        "actions": "open: WIDE HPULL; press: PALM",
        "parts": "edges, edge, sides, corners, rim",
    },
    "scissors": {
        "objects": "scissors, pliers, shears, tongs, wire cutter, hole punch, nail clippers, garden shears, "
        "kitchen scissors, pruners, secateurs, crimper, bolt cutters, salad tongs, barbecue tongs, tin snips, "
        "pinking shears, pair of scissors, wire cutters, pair of pliers, trimming scissors, craft knife pliers",
        "hold": "SCI",
        "use_verbs": "cut, snip, trim, clip, prune, punch, grip, crimp, bend, pick up",
        "use_targets": "the paper, the tape, the thread, the fabric, the cardboard, the wire, the flowers, "
        "the coupon, the nails, the branch, the hair, the label, the sausage, the ice cubes, the cable",
    },
    "trigger": {
        "objects": "spray bottle, drill, glue gun, water gun, trigger sprayer, nail gun, spray gun, soap sprayer, "
        "power drill, cordless drill, water pistol, heat gun, paint sprayer, squirt bottle, cleaning spray, "
        "bathroom cleaner, glass cleaner, toy blaster, impact driver, airbrush, kitchen spray, "
        "multi surface spray, bleach spray, weed sprayer, electric screwdriver, hot glue gun, grease gun, "
        "soldering gun, trigger bottle, garden sprayer, fire extinguisher, foam gun, spray cleaner, "
        "window spray, oven cleaner",
        "hold": "TRIG",
        "use_verbs": "spray, squirt, drill, glue, shoot, fire, nail, clean, wet, spritz",
        "use_targets": "the plant, the window, the table, the wall, the board, the flowers, the counter, "
        "the target, the weeds, the mirror, the wood, the fabric, the car, the floor, a hole, the sink",
        "parts": "trigger, handle, nozzle",
    },
    "pump": {
        "objects": "lotion bottle, soap dispenser, pump bottle, shampoo bottle, hand sanitizer, sauce dispenser, "
        "conditioner bottle, liquid soap, dish soap, foaming soap, perfume bottle, air freshener, "
        "deodorant spray, hairspray, aerosol can, syrup pump, ketchup dispenser, mustard pump, body wash, "
        "face wash, hand cream pump, toothpaste pump, pump sprayer, lotion, shampoo, sanitizer, "
        "spray deodorant, perfume, pump dispenser, hand wash",
        "hold": "PUMP",
        "use_verbs": "pump, dispense, squirt, spray, press",
        "use_targets": "some soap, some lotion, a little shampoo, some sanitizer, the room, some sauce, the air",
        "parts": "pump, pump head, nozzle, top",
    },
    "button": {
        "objects": "button, touchscreen, switch, elevator button, doorbell, small button, light switch, "
        "power button, remote button, calculator, touch screen, phone screen, microwave button, start button, "
        "keypad, icon, call button, reset button, play button, toggle, trackpad, mouse button, piano key, "
        "typewriter key, stop button, emergency stop button, desk bell, number pad, thermostat, touch panel, "
        "screen, kiosk screen, doorbell button, pause button, enter key, send button, lift button, "
        "fan switch, wall switch, key on the keyboard, keyboard keys, tablet screen",
        "hold": "POKE PALM",
        "actions": "press: POKE PALM; grasp: POKE PALM",
    },
    "panel": {
        "objects": "door, drawer, table top, dough, cabinet door, window, wall, car door, trash lid, "
        "dishwasher door, laptop lid, suitcase lid, piano lid, toilet lid, drawer front, sliding door, "
        "pizza dough, clay, playdough, stack of papers, lid of the box, cupboard door, gate, shutter, "
        "door panel, chest of drawers",
        "hold": "PALM",
        "actions": "pull: HPULL HK; open: HPULL HK; press: PALM",
    },
    "pull": {
        "objects": "drawer, drawer handle, door handle, cabinet door, fridge, freezer, lever, ring pull, box lid, "
        "dishwasher, wardrobe, closet door, sliding door, mailbox, trash can lid, car door, locker, "
        "kitchen drawer, desk drawer, cabinet, microwave door, pantry door, medicine cabinet, glove box, "
        "filing cabinet, fridge door, freezer door, cupboard handle, cabinet handle, drawer pull",
        "hold": "HPULL HK",
        "actions": "press: PALM",
        "parts": "handle, edge, lip",
    },
    "debris": {
        "objects": "crumbs, small objects on the table, cards, coins, debris, pile of items, dust, spilled sugar, "
        "rice grains, breadcrumbs, seeds, beads, confetti, glitter, flour, bits, dirt, leaves, shavings, "
        "peanut shells, sawdust, pencil shavings, spilled cereal, popcorn, lego pieces, crumbs of bread, "
        "salt, sugar, cookie crumbs, scraps, eraser dust, loose change",
        "hold": "SWEEP",
    },
    "bulky": {
        "objects": "large box, basketball, big ball, pillow, large container, big bowl, large stuffed toy, "
        "moving box, beach ball, exercise ball, yoga ball, pumpkin, big teddy bear, stack of books, "
        "cardboard box, parcel, package, bean bag, large vase, big plant pot, fish tank, big cushion, "
        "armful of towels, big carton, giant teddy, soccer ball, huge bowl, box of books, stack of plates, "
        "big parcel, microwave oven, printer, crate of bottles, large drum, bundle of clothes, duvet",
        "hold": "SQZ",
    },
    "two_handled": {
        "objects": "pot with two handles, crate, storage box, stretcher, basin, large pan, laundry basket, "
        "big pot, storage bin, roasting pan, paella pan, dutch oven, plastic tub, wash tub, soup pot, "
        "planter, water tank, serving platter, casserole pot, cauldron, tray with handles, baby bath, "
        "bread crate, fruit crate, bin, tub, pot of stew, tote box",
        "hold": "HLIFT SQZ",
        "parts": "handles, two handles, side handles, both handles, handle",
    },
    "twist_open": {
        "objects": "jar, container with screw lid, jam jar, honey jar, peanut butter jar, medicine bottle, "
        "pill bottle, water bottle, soda bottle, jar of sauce, coffee jar, baby food jar, spice jar, thermos, "
        "bottle with cap, bottle of juice, tube of toothpaste, mayonnaise jar, cookie jar, salsa jar, "
        "jar of olives, jar of coffee, bottle of milk, bottle of syrup, sauce bottle, shampoo bottle",
        "hold": "TC",
        "actions": "open: TWIST DISK; close: TWIST DISK; turn: TWIST DISK",
        "parts": "lid, cap, top",
    },
    "knob": {
        "objects": "knob, doorknob, dial, volume knob, stove knob, tap, radio dial, combination lock, "
        "thermostat dial, oven knob, drawer knob, cabinet knob, faucet handle, shower knob, gas knob, "
        "timer dial, valve, water tap, kitchen tap, door knob, light dimmer",
        "hold": "PRS TRI DISK LAT",
    },
}

# the objects a palm supports from below ("carry the X from underneath"), and how a hand holds each otherwise
SUPPORTED = {
    "plate": "DISK WIDE LAT",
    "tray": "WIDE HLIFT",
    "book": "WIDE LAT",
    "tablet": "WIDE LAT",
    "box": "WIDE SQZ",
    "bowl": "DISK WIDE",
    "platter": "WIDE HLIFT",
    "serving dish": "WIDE DISK",
    "plant pot": "TC SQZ",
    "board": "WIDE LAT",
    "dish": "DISK WIDE",
    "baking dish": "WIDE HLIFT",
    "cutting board": "WIDE LAT",
    "cake stand": "DISK WIDE",
    "bowl of soup": "DISK WIDE",
    "tray of drinks": "WIDE HLIFT",
    "stack of plates": "SQZ WIDE",
    "sandwich plate": "DISK WIDE LAT",
    "bowl of salad": "DISK WIDE",
    "tray of cups": "WIDE HLIFT",
    "box of donuts": "WIDE",
    "dinner plate": "DISK WIDE LAT",
    "tray of cookies": "WIDE HLIFT",
    "serving bowl": "DISK WIDE",
    "salad bowl": "DISK WIDE",
    "glass dish": "DISK WIDE",
    "soup bowl": "DISK WIDE",
    "pan of brownies": "WIDE HLIFT",
    "cake": "",
    "birthday cake": "",
    "pizza": "",
    "tart": "",
}
# what one hand steadies while the other works a tool on it, and the tools with their verbs
WORKPIECES = (
    "board, plank, paper, cardboard, bread, loaf, carrot, cucumber, onion, vegetable, fabric, block of wood, "
    "cheese, meat, apple, wire, shelf, box, tube, bottle, log, potato, tomato, sheet of paper, cake, melon, "
    "picture frame, branch, leather strip, foam block, plastic sheet"
)
TOOLS_FOR_WORK = {
    "knife": "cut, slice, chop, dice",
    "saw": "saw, cut",
    "hand saw": "saw, cut",
    "drill": "drill",
    "power drill": "drill",
    "screwdriver": "screw, tighten",
    "scissors": "cut, snip, trim",
    "hammer": "hammer, nail",
    "file": "file, smooth",
    "sandpaper block": "sand, smooth",
    "glue gun": "glue",
    "stapler": "staple",
    "peeler": "peel",
    "grater": "grate",
    "chisel": "carve",
}
# what a verb alone asks for when no tool is named ("stir the soup": a spoon)
IMPLICIT_TOOL_VERBS = {
    "stir": ("TFW SDW WT", "the soup, the tea, the coffee, the sauce, the batter, the paint, the porridge"),
    "whisk": ("TFW SDW", "the eggs, the cream, the batter"),
    "spray": ("TRIG PUMP", "the plants, the window, the table, the flowers, the mirror, the counter"),
    "write": ("WT", "a note, your name, a letter, the address, a list, a message"),
    "sign": ("WT", "the form, the card, the paper, the receipt, the contract"),
    "draw": ("WT", "a circle, a line, a picture, a map, a star, a house"),
    "sketch": ("WT", "a face, the tree, a plan"),
    "sweep": ("SDW TFW", "the floor, the kitchen, the porch, the hallway"),
    "mop": ("SDW TFW", "the floor, the kitchen, the bathroom"),
    "rake": ("SDW TFW", "the leaves, the lawn"),
    "drill": ("TRIG", "a hole in the wall, a hole in the board, into the shelf"),
    "saw": ("SDW TFW STAB LB", "the plank, the branch, the board"),
    "snip": ("SCI", "the thread, the string, the tag, the paper"),
    "trim": ("SCI", "the paper, the thread, the tag, the ribbon edge"),
    "paint": ("WT TFW", "the fence, the wall, the picture, the chair"),
    "vacuum": ("SDW TFW", "the carpet, the floor, the sofa"),
    "scoop": ("TFW SDW", "the ice cream, the rice, the sugar, the flour"),
    "spread": ("TFW SDW", "the butter, the jam, the peanut butter"),
    "comb": ("TFW SDW", "your hair, the doll's hair"),
}
LIQUIDS = "water, milk, juice, coffee, tea, soup, sauce, oil, wine, lemonade, broth, syrup, cream, soda, gravy"
DESTINATIONS = (
    "table, shelf, counter, basket, box, drawer, sink, bin, bowl, cupboard, tray, desk, bed, floor, bag, "
    "cup, plate, fridge, dishwasher, rack, bench, windowsill, chair, stool, cart, pan, pot, bucket, crate, "
    "trash, hook, bathtub, cabinet, top shelf, kitchen island, coffee table, nightstand"
)
PLACES = (
    "table, shelf, counter, floor, desk, drawer, fridge, cupboard, kitchen, bench, bed, couch, windowsill, "
    "top shelf, workbench, sink, dresser, garage, porch, car, bag, box, stove, oven, cabinet, chair, tray"
)
SURFACES = "table, counter, desk, floor, bench, tray, shelf, plate, cutting board, stove, seat, windowsill"

# verbs per action group, as they open a clause
GRASP_VERBS = (
    "pick up, grab, take, get, lift, hold, carry, bring, fetch, move, collect, retrieve, snatch, raise, "
    "take out, grasp, grip, pick, lift up, bring over, hold up, get out, take down, carry over"
)
PLACE_VERBS = "put, place, set, set down, drop, lay, leave, stow, return, put back, hang"
PRESS_VERBS = "press, push, tap, poke, hit, click, push down, press down on"
SWITCH_VERBS = "flip, flick, toggle, switch on, switch off, turn on, turn off"
PULL_VERBS = "open, pull open, pull, yank open, slide open, pull out"
PUSH_PANEL = "push, shut, close, press, slam, push closed, push shut, flatten, hold down, press down"
OPEN_VERBS = "open, unscrew, twist off the lid of, take the lid off, take the cap off, unscrew the cap of"
CLOSE_VERBS = "close, screw the lid back on, put the cap back on, tighten the lid of"
TURN_VERBS = "turn, twist, rotate, adjust, turn on, turn off"
SQUEEZE_VERBS = "squeeze, squish, press"
WRING_VERBS = "wring out, wring, twist out"
SWEEP_VERBS = "sweep, brush, wipe, clear, push, gather, scrape, swipe"
THROW_VERBS = "throw, toss, roll, catch, bounce"
POUR_VERBS = "pour, empty, tip out, dump"
HANDS_TO_PERSON = "hand me, pass me, give me, bring me, get me, fetch me, toss me"

# how a command is opened and closed, per style
WRITTEN_LEADS = (
    "|Please |Could you |Can you |I want to |I'd like you to |Now |Go ahead and |I need you to |Would you |"
    "Kindly |I want you to |Next, |First, |Would you please |Let's |Time to |Could you please |Try to |"
    "I would like to |Help me "
)
SPOKEN_LEADS = (
    "|um |uh |so |okay |ok so |hey |can you |could you |can u |i want you to |lets |yeah |right |alright |"
    "um so |uh can you |okay now |so um |hey can you |could you uh |now |i need you to |would you |"
    "um could you |alright so |ok |so like |er |hmm "
)
WRITTEN_TAILS = "||| for me| please| now| carefully| gently|, please| slowly"
SPOKEN_TAILS = "|||| for me| please| thanks| real quick| for a sec| yeah| okay| now| ok thanks| if you can"
INDIRECT = (
    "could you grab me {o}|can i have {o}|i need {o}|would you mind getting {o}|do you mind passing me {o}|"
    "can you get me {o}|i'd love it if you could grab {o}|mind handing me {o}|help me get {o}|"
    "i could use {o}|can you pass {o} over|would you pass me {o}"
)
FILLER_WORDS = "um, uh, like, you know, er, i mean, uhm"
# misheard forms a transcriber may give for a verb or word
MISHEARD = {
    "pour": "poor, pore",
    "pick": "pic, pik",
    "grab": "grap, crab",
    "wring": "ring",
    "knead": "need",
    "whisk": "wisk",
    "lift": "left",
    "wipe": "whip",
    "scoop": "scoup",
    "hold": "old, hole",
    "place": "plays",
    "cup": "cop",
    "mug": "mog",
    "flour": "flower",
    "tea": "tee",
    "two": "to, too",
    "handle": "handel",
}
