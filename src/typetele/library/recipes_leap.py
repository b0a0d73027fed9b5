"""Design recipes of the built-in types on the LEAP hand (right-hand palm frame).

Palm frame of the LEAP model: fingers point along +x, the palm faces -z (its front
surface is near z = -0.035 m), the thumb sits on the +y side; index, middle and ring
lie near y = 0, -0.046 and -0.092 m. Joints per finger (index ``if``, middle ``mf``,
ring ``rf``): ``mcp`` flexion, ``rot`` side motion (positive towards -y), ``pip``,
``dip``; thumb ``th``: ``cmc`` brings it in front of the palm, ``axl`` twists it,
``mcp`` swings it towards the fingers, ``ipl`` bends its tip.

:mod:`typetele.library.design` turns these into the stretch and contract postures
stored in the type files; ``typetele library design`` re-runs it.
"""

from __future__ import annotations

import math

from typetele.library.design import BodyRecipe, HoldRecipe, ObjectRecipe, RoleRecipe
from typetele.library.schema import Part

AXIS_Y = (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)  # cylinder axis along palm y
AXIS_X = (math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0)  # cylinder axis along the fingers
PALM_FRONT = -0.035


def finger(prefix: str, mcp: float = 0.0, rot: float = 0.0, pip: float = 0.0, dip: float = 0.0) -> dict[str, float]:
    """Joint angles of one long finger (prefix ``if``, ``mf`` or ``rf``)."""
    return {f"{prefix}_mcp": mcp, f"{prefix}_rot": rot, f"{prefix}_pip": pip, f"{prefix}_dip": dip}


def thumb(cmc: float = 0.0, axl: float = 0.0, mcp: float = 0.0, ipl: float = 0.0) -> dict[str, float]:
    return {"th_cmc": cmc, "th_axl": axl, "th_mcp": mcp, "th_ipl": ipl}


def fingers(mcp: float = 0.0, pip: float = 0.0, dip: float = 0.0, spread: float = 0.0) -> dict[str, float]:
    """All three long fingers flexed alike; ``spread`` > 0 fans index and ring outwards."""
    return {
        **finger("if", mcp, -spread, pip, dip),
        **finger("mf", mcp, 0.0, pip, dip),
        **finger("rf", mcp, spread, pip, dip),
    }


def merge(*parts: dict[str, float]) -> dict[str, float]:
    out: dict[str, float] = {}
    for part in parts:
        out.update(part)
    return out


CURLED = dict(mcp=1.3, pip=1.4, dip=1.2)
OPEN = fingers(mcp=0.1, pip=0.05)
FIST = fingers(mcp=1.6, pip=1.6, dip=1.3)
THUMB_READY = thumb(cmc=0.9, axl=0.0, mcp=0.2, ipl=0.1)
THUMB_WRAP = thumb(cmc=1.7, axl=0.3, mcp=0.9, ipl=1.0)


def _cylinder_y(
    radius: float,
    half_length: float,
    x: float,
    y: float,
    size_class: str,
    gap: float = 0.004,
    fingers_: tuple[str, ...] = (),
) -> ObjectRecipe:
    return ObjectRecipe(
        shape="cylinder",
        size=(radius, half_length),
        size_class=size_class,
        pos=(x, y, PALM_FRONT - radius - gap),
        quat=AXIS_Y,
        fingers=fingers_,
    )


def sphere(radius: float, pos: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Part:
    return Part(shape="sphere", size=(radius,), pos=pos)


def cylinder(
    radius: float,
    half_length: float,
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0),
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0),
) -> Part:
    return Part(shape="cylinder", size=(radius, half_length), pos=pos, quat=quat)


def box(
    half: tuple[float, float, float],
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0),
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0),
) -> Part:
    return Part(shape="box", size=half, pos=pos, quat=quat)


def held(name: str, mass: float, *parts: Part, at: int | None = 0) -> HoldRecipe:
    """A hold test of one body: ``parts`` in the frame of design object ``at`` (None: the palm frame)."""
    return HoldRecipe(name=name, bodies=[BodyRecipe(name=name, mass=mass, parts=parts, at=at)])


RECIPES: dict[str, dict[str, RoleRecipe]] = {}


def add(type_id: str, role: str = "hand", **kwargs: object) -> None:
    RECIPES.setdefault(type_id, {})[role] = RoleRecipe(**kwargs)  # type: ignore[arg-type]


# --------------------------------------------------------------------- general grasps
add(
    "thick_cylinder_grasp",
    stretch=merge(OPEN, THUMB_READY),
    closure=merge(FIST, THUMB_WRAP),
    objects=[_cylinder_y(0.035, 0.075, 0.035, -0.04, "medium")],
    holds=[held("bottle", 0.5, cylinder(0.035, 0.1))],
)
add(
    "small_diameter_wrap",
    stretch=merge(OPEN, THUMB_READY),
    closure=fingers(1.6, 1.88, 2.0),  # every link curls until it rests on the rod: a fist around it
    squeeze=0.15,
    reach={"thumb": 0},
    objects=[_cylinder_y(0.013, 0.12, 0.03, -0.04, "small", fingers_=("index", "middle", "ring"))],
    holds=[held("broom handle", 0.4, cylinder(0.013, 0.15))],
)
add(
    "three_finger_wrap_grasp",
    stretch=merge(finger("if", 0.1), finger("mf", 0.1), finger("rf", **CURLED), THUMB_READY),
    closure=merge(
        finger("if", 1.6, 0, 1.6, 1.3),
        finger("mf", 1.6, 0, 1.6, 1.3),
        finger("rf", **CURLED),
    ),
    reach={"thumb": 0},
    finger_roles={"ring": "fixed"},
    objects=[_cylinder_y(0.016, 0.05, 0.03, -0.02, "small")],
    holds=[held("spatula handle", 0.08, cylinder(0.016, 0.09))],
)
add(
    "curved_handle_grasp",
    stretch=merge(fingers(0.05, 0.1), thumb(cmc=0.4, mcp=0.3)),
    closure=fingers(1.1, 1.7, 1.3),
    reach={"thumb": (0, (0.0, 0.045, 0.0))},
    squeeze=0.03,
    objects=[_cylinder_y(0.009, 0.07, 0.02, -0.045, "small", gap=0.016)],
)
add(
    "power_sphere_grasp",
    stretch=merge(fingers(0.05, 0.05, spread=0.25), THUMB_READY),
    closure=merge(fingers(1.6, 1.6, 1.3, spread=0.25), thumb(cmc=1.7, axl=0.2, mcp=0.7, ipl=0.9)),
    objects=[ObjectRecipe(shape="sphere", size=(0.034,), size_class="medium", pos=(0.03, -0.04, PALM_FRONT - 0.038))],
    holds=[held("ball", 0.2, sphere(0.034))],
)
PINCH_POINT = (0.0, 0.0, -0.125)  # where the LEAP thumb and a curled index fingertip can meet
add(
    "precision_sphere_grasp",
    stretch=merge(fingers(0.2, 0.1, spread=0.2), THUMB_READY),
    closure=merge(
        finger("if", 0.8, 0.1, 0.6, 0.5), finger("mf", 0.8, 0.0, 0.6, 0.5), finger("rf", 0.8, -0.1, 0.6, 0.5)
    ),
    reach={"thumb": 0},
    objects=[
        ObjectRecipe(
            shape="sphere",
            size=(0.022,),
            size_class="medium",
            fingers=("thumb", "index", "middle"),
            offset=(-0.01, 0.0, 0.005),
        )
    ],
    holds=[held("egg", 0.06, sphere(0.022))],
)
add(
    "tripod_pinch",
    stretch=merge(finger("if", 0.3, -0.05, 0.2), finger("mf", 0.3, 0.1, 0.2), finger("rf", **CURLED), THUMB_READY),
    closure=finger("rf", **CURLED),
    reach={"thumb": 0, "index": (0, (0.0, 0.015, 0.0)), "middle": (0, (0.0, -0.02, 0.0))},
    finger_roles={"ring": "fixed"},
    objects=[ObjectRecipe(shape="sphere", size=(0.011,), size_class="small", pos=(0.005, -0.015, -0.125))],
    holds=[held("grape", 0.01, sphere(0.011)), held("dice", 0.01, box((0.008, 0.008, 0.008)))],
)
add(
    "tip_pinch",
    stretch=merge(finger("if", 0.3, 0.0, 0.2), finger("mf", **CURLED), finger("rf", **CURLED), THUMB_READY),
    reach={"thumb": 0, "index": 0},
    order=("thumb", "index"),
    finger_roles={"middle": "fixed", "ring": "fixed"},
    objects=[ObjectRecipe(shape="sphere", size=(0.0055,), size_class="tiny", pos=PINCH_POINT)],
)
add(
    "lateral_pinch",
    stretch=merge(
        finger("if", 1.0, 0.0, 1.2, 0.8), finger("mf", **CURLED), finger("rf", **CURLED), thumb(cmc=0.0, mcp=-0.4)
    ),
    reach={"thumb": (0, (0.0, 0.004, 0.0))},
    finger_roles={"index": "fixed", "middle": "fixed", "ring": "fixed"},
    objects=[
        ObjectRecipe(
            shape="box",
            size=(0.015, 0.0012, 0.015),
            size_class="small",
            fingers=("thumb", "index"),
            pos=(-0.02, 0.0125, -0.085),
        )
    ],
    holds=[held("key", 0.02, box((0.015, 0.0012, 0.015)))],
)
add(
    "writing_tripod",
    stretch=merge(finger("if", 0.4, 0.0, 0.3), finger("mf", 0.5, -0.1, 0.4), finger("rf", **CURLED), THUMB_READY),
    closure=finger("rf", **CURLED),
    reach={"thumb": (0, (0.0, 0.006, 0.0)), "index": (0, (0.0, 0.004, 0.006)), "middle": (0, (0.0, -0.028, 0.0))},
    finger_roles={"ring": "fixed"},
    objects=[
        ObjectRecipe(shape="cylinder", size=(0.005, 0.07), size_class="small", quat=AXIS_X, pos=(0.0, -0.008, -0.125))
    ],
    holds=[held("pen", 0.015, cylinder(0.005, 0.07))],
)
add(
    "hook_grasp",
    stretch=merge(fingers(0.05, 0.1), thumb(cmc=0.2, mcp=0.4)),
    closure=merge(fingers(0.15, 1.8, 1.5), thumb(cmc=0.2, mcp=0.4)),
    finger_roles={"thumb": "fixed"},
    objects=[_cylinder_y(0.01, 0.07, 0.085, -0.045, "small", gap=0.012)],
    holds=[held("bag handle", 2.0, cylinder(0.01, 0.07))],
)
add(
    "power_disk_grasp",
    stretch=merge(fingers(0.2, 0.1, spread=0.3), THUMB_READY),
    closure=fingers(1.4, 1.0, 0.8, spread=0.3),
    reach={"thumb": 0},
    objects=[
        ObjectRecipe(shape="cylinder", size=(0.04, 0.01), size_class="medium", pos=(0.045, -0.04, PALM_FRONT - 0.03))
    ],
    holds=[held("jar lid", 0.1, cylinder(0.04, 0.01))],
)
add(
    "soft_object_grasp",
    stretch=merge(fingers(0.1, 0.1, spread=0.15), THUMB_READY),
    closure=merge(fingers(1.3, 1.1, 0.8, spread=0.15), thumb(cmc=1.5, axl=0.2, mcp=0.6, ipl=0.6)),
    squeeze=0.04,
    objects=[ObjectRecipe(shape="sphere", size=(0.05,), size_class="large", pos=(0.04, -0.04, PALM_FRONT - 0.058))],
    holds=[held("plush toy", 0.15, sphere(0.05))],
)

# --------------------------------------------------------------------- robot-exclusive grasps
add(
    "three_finger_load_bearing_wrap",
    stretch=merge(fingers(0.1, 0.1), thumb(cmc=0.3, mcp=0.1)),
    # the fingers curl until every link rests on the handle, the tips coming back under it,
    # and press on (a 1.6 kg kettle hangs on them whichever way it pulls)
    closure=fingers(1.3, 1.88, 2.0),
    reach={"thumb": (0, (0.01, 0.05, 0.0))},
    squeeze=0.2,
    objects=[_cylinder_y(0.014, 0.09, 0.02, -0.04, "small", gap=0.01)],
    holds=[held("kettle handle", 1.6, cylinder(0.014, 0.09))],
)
add(
    "dual_object_grasp",
    stretch=merge(
        finger("if", 0.2, -0.35, 0.1), finger("mf", 0.2, -0.15, 0.1), finger("rf", 0.2, 0.35, 0.1), THUMB_READY
    ),
    closure=merge(finger("if", 1.1, -0.35, 0.6, 0.4), finger("mf", 0.2, 0.25, 0.1), finger("rf", 0.2, -0.25, 0.1)),
    reach={"thumb": 0},
    objects=[
        ObjectRecipe(
            shape="cylinder",
            size=(0.016, 0.03),
            size_class="small",
            fingers=("thumb", "index"),
            offset=(-0.01, 0.02, -0.01),
        ),
        ObjectRecipe(
            shape="cylinder",
            size=(0.011, 0.03),
            size_class="small",
            pos=(0.105, -0.069, -0.03),
            fingers=("middle", "ring"),
        ),
    ],
    holds=[
        HoldRecipe(
            name="two cylinders",
            bodies=[
                BodyRecipe(name="cup", mass=0.1, parts=[cylinder(0.016, 0.04)], at=0),
                BodyRecipe(name="marker", mass=0.03, parts=[cylinder(0.011, 0.05)], at=1),
            ],
        )
    ],
)
add(
    "wide_span_grasp",
    stretch=merge(finger("if", 0.0, -0.4), finger("mf", 0.0), finger("rf", 0.0, 0.5), thumb(cmc=0.0, mcp=-0.3)),
    closure=merge(
        finger("if", 0.5, -0.1, 0.3),
        finger("mf", 0.5, 0.0, 0.3),
        finger("rf", 0.5, 0.3, 0.3),
        thumb(cmc=0.5, axl=0.0, mcp=0.5, ipl=0.6),
    ),
    objects=[ObjectRecipe(shape="box", size=(0.11, 0.095, 0.008), size_class="extra_large", pos=(0.05, 0.0, -0.06))],
)
add(
    "scissors_grasp",
    # the loops open about 8 cm between thumb and index tips and close to 3 cm: a short,
    # strong stroke rather than a whole-hand sweep
    stretch=merge(
        finger("if", 0.95, 0.0, 0.7, 0.3),
        finger("mf", 0.8, 0.0, 0.6, 0.4),
        finger("rf", **CURLED),
        thumb(cmc=1.1, axl=0.0, mcp=0.2, ipl=0.0),
    ),
    closure=merge(finger("if", 1.2, 0.0, 0.7, 0.4), finger("mf", 0.8, 0.0, 0.6, 0.4), finger("rf", **CURLED)),
    reach={"thumb": 0},
    finger_roles={"middle": "fixed", "ring": "fixed"},
    objects=[
        ObjectRecipe(
            shape="box",
            size=(0.012, 0.014, 0.006),
            size_class="small",
            fingers=("thumb", "index"),
            offset=(-0.01, 0.01, -0.012),
        )
    ],
)
add(
    "trigger_grasp",
    stretch=merge(finger("if", 0.35, 0.0, 0.3, 0.2), finger("mf", 0.1), finger("rf", 0.1), THUMB_READY),
    closure=merge(
        finger("if", 1.0, 0.0, 1.2, 0.9),
        finger("mf", 1.6, 0.0, 1.6, 1.3),
        finger("rf", 1.6, 0.0, 1.6, 1.3),
    ),
    reach={"thumb": (0, (0.0, 0.04, 0.0))},
    objects=[
        _cylinder_y(0.016, 0.045, 0.03, -0.075, "small", fingers_=("middle", "ring", "thumb")),
        # the trigger: the index rests on it early in the closure and pulls it 12 mm
        ObjectRecipe(
            shape="box",
            size=(0.003, 0.005, 0.01),
            size_class="tiny",
            pos=(0.068, 0.0, -0.122),
            fingers=("index",),
            travel=0.012,
        ),
    ],
    holds=[held("spray bottle", 0.4, cylinder(0.016, 0.06))],
)
add(
    "pump_press_grasp",
    stretch=merge(finger("if", 0.0, 0.0, 0.0), finger("mf", 0.2), finger("rf", 0.2), THUMB_READY),
    closure=merge(
        finger("if", 0.9, 0.0, 0.3, 0.2),
        finger("mf", 1.6, 0.0, 1.6, 1.3),
        finger("rf", 1.6, 0.0, 1.6, 1.3),
    ),
    reach={"thumb": 0},
    objects=[
        _cylinder_y(0.02, 0.035, 0.03, -0.075, "medium", fingers_=("middle", "ring", "thumb")),
        # the pump head: the index presses it down 10 mm
        ObjectRecipe(
            shape="box",
            size=(0.005, 0.005, 0.004),
            size_class="tiny",
            pos=(0.117, 0.0, -0.072),
            fingers=("index",),
            travel=0.01,
        ),
    ],
    holds=[held("pump bottle", 0.4, cylinder(0.02, 0.07))],
)
add(
    "finger_clamp",
    stretch=merge(
        finger("if", 0.1, -0.3), finger("mf", 0.1, 0.3), finger("rf", **CURLED), thumb(cmc=1.0, mcp=0.8, ipl=0.6)
    ),
    squeeze=0.03,
    closure=merge(
        finger("if", 0.1, 0.35), finger("mf", 0.1, -0.35), finger("rf", **CURLED), thumb(cmc=1.0, mcp=0.8, ipl=0.6)
    ),
    finger_roles={"thumb": "fixed", "ring": "fixed"},
    objects=[ObjectRecipe(shape="box", size=(0.03, 0.0008, 0.012), size_class="small", pos=(0.105, -0.023, -0.025))],
    holds=[held("card", 0.005, box((0.03, 0.0008, 0.012)))],
)

# --------------------------------------------------------------------- non-grasp types
add(
    "flat_palm_press",
    stretch=merge(fingers(0.3, 0.3, 0.2, spread=0.1), thumb(cmc=0.4, mcp=0.3, ipl=0.2)),
    closure=merge(fingers(0.0, 0.0, 0.0), thumb(cmc=0.1, mcp=0.6)),
)
add(
    "index_poke",
    stretch=merge(finger("if", 0.0), finger("mf", 0.2, 0.0, 0.2), finger("rf", 0.2, 0.0, 0.2), thumb(cmc=0.4, mcp=0.3)),
    closure=merge(
        finger("if", 0.0), finger("mf", **CURLED), finger("rf", **CURLED), thumb(cmc=1.2, axl=0.0, mcp=1.2, ipl=0.6)
    ),
    finger_roles={"index": "fixed"},
)
add(
    "palm_up_support",
    stretch=merge(fingers(0.0, 0.0, 0.0, spread=0.05), thumb(cmc=0.2, mcp=0.2)),
    closure=merge(fingers(0.4, 0.3, 0.2, spread=0.05), thumb(cmc=0.7, mcp=0.5, ipl=0.3)),
)
add(
    "hook_pull",
    stretch=merge(finger("if", 0.1), finger("mf", 0.1), finger("rf", 0.8, 0.0, 0.8, 0.5), thumb(cmc=0.3, mcp=0.3)),
    closure=merge(
        finger("if", 0.2, 0.0, 1.6, 1.4),
        finger("mf", 0.2, 0.0, 1.6, 1.4),
        finger("rf", 0.8, 0.0, 0.8, 0.5),
        thumb(cmc=0.3, mcp=0.3),
    ),
    finger_roles={"thumb": "fixed", "ring": "fixed"},
)
add(
    "edge_sweep",
    stretch=merge(fingers(0.35, 0.3, 0.2, spread=0.1), thumb(cmc=0.3, mcp=0.5)),
    closure=merge(finger("if", 0.0, 0.1), finger("mf", 0.0), finger("rf", 0.0, -0.1), thumb(cmc=0.2, mcp=1.1, ipl=0.2)),
)

# --------------------------------------------------------------------- bimanual types
add(
    "bimanual_squeeze",
    "squeezer",
    stretch=merge(fingers(0.0, 0.0, 0.0), thumb(cmc=0.3, mcp=0.2)),
    closure=merge(fingers(0.9, 0.6, 0.4), thumb(cmc=0.9, mcp=0.4, ipl=0.3)),
    squeeze=0.04,
    objects=[
        ObjectRecipe(
            shape="box",
            size=(0.12, 0.12, 0.1),
            size_class="extra_large",
            fingers=("index", "middle", "ring"),
            pos=(0.04, -0.04, PALM_FRONT - 0.1 - 0.03),
        )
    ],
)
add(
    "bimanual_handle_lift",
    "lifter",
    stretch=merge(OPEN, THUMB_READY),
    closure=FIST,
    reach={"thumb": 0},
    objects=[_cylinder_y(0.012, 0.08, 0.03, -0.04, "small", fingers_=("index", "middle", "ring"))],
)
add(
    "hold_and_twist",
    "holder",
    stretch=merge(OPEN, THUMB_READY),
    closure=merge(FIST, THUMB_WRAP),
    objects=[_cylinder_y(0.037, 0.075, 0.035, -0.04, "medium")],
)
add(
    "hold_and_twist",
    "twister",
    stretch=merge(fingers(0.3, 0.1, spread=0.25), THUMB_READY),
    closure=merge(
        finger("if", 0.8, 0.1, 0.6, 0.5), finger("mf", 0.8, 0.0, 0.6, 0.5), finger("rf", 0.8, -0.1, 0.6, 0.5)
    ),
    reach={"thumb": 0},
    objects=[
        ObjectRecipe(
            shape="cylinder",
            size=(0.02, 0.012),
            size_class="medium",
            fingers=("thumb", "index", "middle"),
            offset=(-0.01, 0.0, 0.005),
        )
    ],
)
add(
    "stabilize_and_operate",
    "stabilizer",
    stretch=merge(finger("if", 0.3, 0.0, 0.2), finger("mf", **CURLED), finger("rf", **CURLED), THUMB_READY),
    closure=merge(finger("if", 1.0, 0.0, 0.5, 0.5), finger("mf", **CURLED), finger("rf", **CURLED)),
    reach={"thumb": 0, "index": 0},
    order=("thumb", "index"),
    finger_roles={"middle": "fixed", "ring": "fixed"},
    objects=[ObjectRecipe(shape="box", size=(0.015, 0.015, 0.001), size_class="small", pos=PINCH_POINT)],
)
add(
    "stabilize_and_operate",
    "operator",
    stretch=RECIPES["scissors_grasp"]["hand"].stretch,
    closure=RECIPES["scissors_grasp"]["hand"].closure,
    reach=RECIPES["scissors_grasp"]["hand"].reach,
    finger_roles=RECIPES["scissors_grasp"]["hand"].finger_roles,
    objects=RECIPES["scissors_grasp"]["hand"].objects,
)
add(
    "handover",
    "giver",
    stretch=merge(OPEN, THUMB_READY),
    closure=merge(FIST, THUMB_WRAP),
    objects=[_cylinder_y(0.033, 0.06, 0.035, -0.04, "medium")],
)
add(
    "handover",
    "receiver",
    stretch=merge(fingers(0.0, 0.0, 0.0, spread=0.1), thumb(cmc=0.6)),
    closure=merge(FIST, THUMB_WRAP),
    objects=[_cylinder_y(0.033, 0.06, 0.035, -0.04, "medium")],
)
