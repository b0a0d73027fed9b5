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

import dataclasses
import math

import numpy as np

from typetele.library.design import (
    BodyRecipe,
    HoldRecipe,
    ObjectRecipe,
    PairPlacement,
    PairRecipe,
    RoleRecipe,
    meeting_point,
)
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
LOOP_IN_YZ = (math.cos(-math.pi / 4), 0.0, math.sin(-math.pi / 4), 0.0)  # a loop bulging towards the palm (+z)


def _mug(bar_x: float, bar_y: float, bar_z: float, radius: float, tube: float) -> tuple[ObjectRecipe, Part]:
    """A mug's loop handle, its bar along palm y at (bar_x, bar_y, bar_z), and the mug body beyond it.

    The handle is a half circle (radius m, tube radius m) from the mug's wall out to the bar; the
    mug (9 cm across, 14 cm tall) stands with its axis along palm y.
    """
    centre = (bar_x, bar_y, bar_z - radius)
    handle = ObjectRecipe(
        shape="loop", size=(radius, tube, math.pi / 2), size_class="small", pos=centre, quat=LOOP_IN_YZ
    )
    body = cylinder(0.045, 0.07, (0.0, 0.0, 0.0), AXIS_Y)
    return handle, dataclasses.replace(body, pos=(bar_x, bar_y, bar_z - radius - 0.045))


MUG_HANDLE, MUG_BODY = _mug(0.03, -0.04, PALM_FRONT - 0.008 - 0.004, 0.07, 0.008)
add(
    "curved_handle_grasp",
    # the fingers curl through a jug's loop handle round its bar; the jug's weight hangs off the bar
    stretch=merge(fingers(0.05, 0.1), thumb(cmc=0.4, mcp=0.3)),
    closure=fingers(1.6, 1.88, 2.0),
    reach={"thumb": (0, (0.0, 0.01, 0.05))},  # the thumb closes over the bar's top end, onto the index
    squeeze=0.15,
    objects=[dataclasses.replace(MUG_HANDLE, fingers=("index", "middle", "ring"))],
    holds=[
        HoldRecipe(
            name="jug",
            bodies=[
                BodyRecipe(
                    name="jug",
                    mass=0.35,
                    parts=[
                        Part(shape="loop", size=MUG_HANDLE.size, pos=MUG_HANDLE.pos, quat=MUG_HANDLE.quat),
                        MUG_BODY,
                    ],
                )
            ],
        )
    ],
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


def _at_the_pads(*holds: tuple[str, float, float]):
    """A derive step: test beads and balls (name, radius m, mass kg) where thumb and index pads meet."""

    def derive(hand, stretch, contract):
        point = tuple(float(v) for v in meeting_point(hand, contract, "thumb", "index"))
        radius = holds[0][1]
        bead = ObjectRecipe(shape="sphere", size=(radius,), size_class="tiny", pos=point, fingers=("thumb", "index"))
        return [bead], [held(n, m, sphere(r, point), at=None) for n, r, m in holds]

    return derive


add(
    "tip_pinch",
    # the tips close until they meet end to end (the bead's few millimetres between them)
    stretch=merge(finger("if", 0.3, 0.0, 0.2), finger("mf", **CURLED), finger("rf", **CURLED), THUMB_READY),
    # (targets 12 mm apart about a point in front of the palm where both tips reach; searched on the
    # hold tests: a 6 mm bead and a 2 cm ball)
    closure_tips={"thumb": (-0.005, 0.006, -0.13), "index": (-0.005, -0.006, -0.13)},
    fingers_stop_each_other=True,
    order=("thumb", "index"),
    finger_roles={"middle": "fixed", "ring": "fixed"},
    derive=_at_the_pads(("bead", 0.003, 0.0005), ("ball", 0.01, 0.005)),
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
    # the tripod pinch's fingertips close on a pen lying across them: thumb and index pinch it,
    # the middle finger comes up under it
    stretch=RECIPES["tripod_pinch"]["hand"].stretch,
    closure=finger("rf", **CURLED),
    reach={"thumb": 0, "index": (0, (0.0, 0.015, 0.0)), "middle": (0, (0.0, -0.02, 0.0))},
    finger_roles={"ring": "fixed"},
    objects=[
        ObjectRecipe(shape="cylinder", size=(0.005, 0.07), size_class="small", quat=AXIS_Y, pos=(0.005, -0.015, -0.125))
    ],
    holds=[held("pen", 0.015, cylinder(0.005, 0.07))],
)
add(
    "hook_grasp",
    # the handle lies under the first links; the middle and end links curl down round it and back
    # under it until they rest on it (pip + dip about 3 rad), and press: 2 kg hangs on the hook
    stretch=merge(fingers(0.05, 0.1), thumb(cmc=0.2, mcp=0.4)),
    closure=merge(fingers(0.3, 1.88, 2.0), thumb(cmc=0.2, mcp=0.4)),
    squeeze=0.2,
    finger_roles={"thumb": "fixed"},
    objects=[_cylinder_y(0.01, 0.07, 0.03, -0.045, "small", gap=0.004)],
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
    # a 22 cm plate under the palm, held across its diameter: the thumb and the ring finger splay
    # out beyond its rim with their last links pointing down past its edge, then close inwards
    # (the ring finger by its side swing) and press on the rim; index and middle stay raised
    stretch=merge(
        finger("if", -0.3, -0.2),
        finger("mf", -0.3, 0.0),
        finger("rf", 0.2, 0.7, 0.2, 1.5),
        thumb(cmc=0.6, axl=1.0, mcp=-0.45, ipl=0.6),
    ),
    closure=merge(finger("rf", 0.2, -0.3, 0.2, 1.5), thumb(cmc=0.6, axl=1.0, mcp=0.6, ipl=0.6)),
    finger_roles={"index": "fixed", "middle": "fixed"},
    squeeze=0.1,
    objects=[
        ObjectRecipe(
            shape="cylinder",
            size=(0.11, 0.005),
            size_class="extra_large",
            pos=(-0.02, -0.008, -0.076),
            fingers=("thumb", "ring"),
        )
    ],
    holds=[held("plate", 0.3, cylinder(0.11, 0.005))],
)
RING_RADIUS, RING_TUBE = 0.021, 0.0025  # m: a finger loop round a LEAP fingertip (2 x 3 cm across)
BLADE_LENGTH = 0.07  # m
SCISSORS_CLOSED = 0.8  # the blades meet after this share of the fingers' stroke; the rest presses them shut


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _z_to(direction) -> tuple[float, float, float, float]:
    import mujoco

    quat = np.zeros(4)
    mujoco.mju_quatZ2Vec(quat, _unit(direction))
    return tuple(float(q) for q in quat)  # type: ignore[return-value]


def _scissors_around_tips(hand, stretch, contract):
    """A derive step: a pair of scissors built round the thumb and index paths from stretch to contract.

    The hinge axis is the normal of the plane the four fingertip positions lie in; the pivot is
    where both fingertip paths are arcs about one point (their chords' perpendicular bisectors
    meet); each half is a finger loop round its fingertip at the stretch (its ring's axis along the
    finger's last link), a bar to the pivot and a blade beyond it. The blades meet after
    :data:`SCISSORS_CLOSED` of the stroke. Design objects: the two loops, as parts the fingers
    push through their stroke (``travel``).
    """
    import mujoco

    from typetele.kinematics import FingertipFK
    from typetele.library.design import BodyRecipe, HoldRecipe
    from typetele.library.schema import Hinge

    mirror = np.array([1.0, -1.0, 1.0]) if hand.spec.side == "left" else np.ones(3)
    fk = FingertipFK(hand)
    names = ("thumb", "index")
    ids = [hand.fingers.index(f) for f in names]
    tips_s, tips_c = fk.positions(stretch)[ids] * mirror, fk.positions(contract)[ids] * mirror
    data = mujoco.MjData(hand.model)
    data.qpos[:] = stretch
    mujoco.mj_kinematics(hand.model, data)
    along = []
    for finger, tip in zip(names, tips_s, strict=True):
        last = hand.model.joint(hand.joint_names[hand.finger_joints[finger][-1]]).id
        along.append(_unit(tip - data.xanchor[last] * mirror))
    points = np.vstack([tips_s, tips_c])
    centre = points.mean(axis=0)
    normal = np.linalg.svd(points - centre)[2][2]
    u = _unit(tips_s[0] - centre - (tips_s[0] - centre) @ normal * normal)
    v = np.cross(normal, u)

    def flat(p):
        return np.array([(p - centre) @ u, (p - centre) @ v])

    chords = np.stack([flat(tips_c[k]) - flat(tips_s[k]) for k in range(2)])
    mids = np.array([chords[k] @ (flat(tips_c[k]) + flat(tips_s[k])) / 2 for k in range(2)])
    pivot_2d = np.linalg.solve(chords, mids)
    pivot = centre + pivot_2d[0] * u + pivot_2d[1] * v

    def turn(k):
        a, b = flat(tips_s[k]) - pivot_2d, flat(tips_c[k]) - pivot_2d
        return float(np.arctan2(a[0] * b[1] - a[1] * b[0], a @ b))

    closing = turn(1) - turn(0)  # the index half turns this much against the thumb half
    meet = np.array([SCISSORS_CLOSED * closing, 0.0]) if closing < 0 else np.array([0.0, SCISSORS_CLOSED * closing])
    slack = 0.1  # rad: the open scissors may open a little further
    hinge_range = (float(meet[0] - (slack if closing > 0 else 0.0)), float(meet[1] + (slack if closing < 0 else 0.0)))
    out_dir = -_unit(sum(_unit(t - pivot) for t in tips_s))  # the blades point away from the loops
    objects, halves = [], []
    for k, finger in enumerate(names):
        ring_at = tips_s[k] - 0.012 * along[k]
        ring = Part(shape="loop", size=(RING_RADIUS, RING_TUBE, math.pi), pos=tuple(ring_at), quat=_z_to(along[k]))
        bar = Part(
            shape="capsule",
            size=(0.003, float(np.linalg.norm(ring_at - pivot)) / 2 - RING_RADIUS / 2),
            pos=tuple((ring_at + pivot) / 2),
            quat=_z_to(ring_at - pivot),
        )
        tilt = 0.08 if k == 0 else -0.08  # the blades cross at the pivot
        blade_dir = _unit(out_dir + tilt * np.cross(normal, out_dir))
        blade = Part(
            shape="box",
            size=(0.004, 0.0012, BLADE_LENGTH / 2),
            pos=tuple(pivot + (BLADE_LENGTH / 2) * blade_dir + (0.002 if k else -0.002) * normal),
            quat=_z_to(blade_dir),
        )
        halves.append([ring, bar, blade])
        travel = float(np.linalg.norm(tips_c[k] - tips_s[k]))
        objects.append(
            ObjectRecipe(
                shape="loop",
                size=ring.size,
                size_class="small",
                pos=ring.pos,
                quat=ring.quat,
                fingers=(finger,),
                travel=round(travel, 4),
            )
        )
    hinge = Hinge(
        to="thumb half", pos=tuple(float(x) for x in pivot), axis=tuple(float(x) for x in normal), range=hinge_range
    )
    scissors = HoldRecipe(
        name="scissors",
        bodies=[
            BodyRecipe(name="thumb half", mass=0.04, parts=halves[0], at=None),
            BodyRecipe(name="index half", mass=0.04, parts=halves[1], at=None, hinge=hinge),
        ],
    )
    return objects, [scissors]


add(
    "scissors_grasp",
    # the loops open about 8 cm between thumb and index tips and close to 3 cm: a short,
    # strong stroke rather than a whole-hand sweep. The pair of scissors is built round the
    # fingertips' paths (the sim's scissors task is shaped the same way)
    stretch=merge(
        finger("if", 0.95, 0.0, 0.7, 0.3),
        finger("mf", 0.8, 0.0, 0.6, 0.4),
        finger("rf", **CURLED),
        thumb(cmc=1.1, axl=0.0, mcp=0.2, ipl=0.0),
    ),
    closure=merge(
        finger("if", 1.2333, 0.0, 0.7, 0.4433),
        finger("mf", 0.8, 0.0, 0.6, 0.4),
        finger("rf", **CURLED),
        thumb(cmc=1.314, axl=0.0693, mcp=0.0594, ipl=0.3532),
    ),
    finger_roles={"middle": "fixed", "ring": "fixed"},
    derive=_scissors_around_tips,
)
add(
    "trigger_grasp",
    stretch=merge(finger("if", 0.35, 0.0, 0.3, 0.2), finger("mf", 0.1), finger("rf", 0.1), THUMB_READY),
    closure=merge(
        finger("if", 1.0, 0.0, 1.2, 0.9),
        finger("mf", 1.6, 0.0, 1.88, 2.0),  # middle and ring curl until every link rests on the handle
        finger("rf", 1.6, 0.0, 1.88, 2.0),
    ),
    squeeze=0.15,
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
    # open hand: flat, fingers a little apart; closed hand: flat, fingers together, thumb alongside.
    # The thumb lies back in the palm's plane (cmc -0.3) so that the palm, not the thumb, meets the surface
    stretch=merge(fingers(0.0, 0.0, 0.0, spread=0.1), thumb(cmc=-0.3)),
    closure=merge(fingers(0.0, 0.0, 0.0), thumb(cmc=-0.3, mcp=0.6)),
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
    # a flat hand that cups a little: a tray that a plate rests on
    stretch=merge(fingers(0.0, 0.0, 0.0, spread=0.05), thumb(cmc=-0.3)),
    closure=merge(fingers(0.2, 0.15, 0.1, spread=0.05), thumb(cmc=0.3, mcp=0.3)),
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
    # open hand: flat, fingers pressed together, thumb tucked; closed hand: the fingers cup into a
    # curved wall that corrals what it sweeps
    stretch=merge(finger("if", 0.0, 0.1), finger("mf", 0.0), finger("rf", 0.0, -0.1), thumb(cmc=0.2, mcp=1.1, ipl=0.2)),
    closure=merge(
        finger("if", 0.35, 0.1, 0.3, 0.2),
        finger("mf", 0.35, 0.0, 0.3, 0.2),
        finger("rf", 0.35, -0.1, 0.3, 0.2),
        thumb(cmc=0.2, mcp=1.1, ipl=0.2),
    ),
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
WIRE_OUT = 0.03  # m: the wire's centre lies this far beyond the pinch
WIRE_AXIS = (0.0, 0.0, -1.0)  # the wire sticks out from the pinch away from the palm


def _wire_at_the_pads(hand, stretch, contract):
    """A derive step: a 2 g wire pinched near one end where thumb and index pads meet, its free end
    sticking out away from the palm (for the other hand's scissors)."""
    point = np.asarray(meeting_point(hand, contract, "thumb", "index"))
    wire = Part(
        shape="cylinder", size=(0.002, 0.04), pos=tuple(point + WIRE_OUT * np.asarray(WIRE_AXIS)), quat=_z_to(WIRE_AXIS)
    )
    design = ObjectRecipe(
        shape="cylinder", size=wire.size, size_class="small", pos=wire.pos, quat=wire.quat, fingers=("thumb", "index")
    )
    return [design], [held("wire", 0.002, wire, at=None)]


add(
    "stabilize_and_operate",
    "stabilizer",
    # the steadying hand is a tip pinch on the workpiece (a wire the other hand cuts)
    stretch=RECIPES["tip_pinch"]["hand"].stretch,
    closure_tips=RECIPES["tip_pinch"]["hand"].closure_tips,
    fingers_stop_each_other=True,
    order=("thumb", "index"),
    finger_roles={"middle": "fixed", "ring": "fixed"},
    derive=_wire_at_the_pads,
)
RECIPES["stabilize_and_operate"]["operator"] = RECIPES["scissors_grasp"]["hand"]  # the tool hand works scissors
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


# --------------------------------------------------------------------- bimanual pair tests
# Each side's role object is posed in the pair frame (the shared object's frame); the palms follow.
FLIP_X = (0.0, 1.0, 0.0, 0.0)  # half a turn about x: the other side of the object
FLIP_Z = (0.0, 0.0, 0.0, 1.0)  # half a turn about z (a cylinder's axis): the other side of it
SQUEEZED_BOX = RECIPES["bimanual_squeeze"]["squeezer"].objects[0]
PAIRS: dict[str, PairRecipe] = {
    # palms on opposite faces of the box, 8 mm from them; the fingers press on it
    "bimanual_squeeze": PairRecipe(
        placements={"right": PairPlacement(), "left": PairPlacement(quat=FLIP_X)},
        bodies=[BodyRecipe(name="box", mass=1.0, parts=[box((0.12, 0.12, 0.122))])],
    ),
    # one long bar (two handles 30 cm apart) over a 2 kg crate
    "bimanual_handle_lift": PairRecipe(
        placements={"right": PairPlacement(pos=(0.0, 0.0, -0.15)), "left": PairPlacement(pos=(0.0, 0.0, 0.15))},
        bodies=[
            BodyRecipe(
                name="crate",
                mass=2.0,
                parts=[cylinder(0.012, 0.3), box((0.06, 0.1, 0.12), (-0.09, 0.0, 0.0))],
            )
        ],
    ),
    # the holder's bottle (its frame is the pair frame), the cap on its top end under the twister
    "hold_and_twist": PairRecipe(
        placements={"left": PairPlacement(pos=(0.0, 0.0, -0.02)), "right": PairPlacement(pos=(0.0, 0.0, 0.067))},
        bodies=[
            BodyRecipe(
                name="bottle",
                mass=0.5,
                parts=[cylinder(0.037, 0.075, (0.0, 0.0, -0.02)), cylinder(0.02, 0.012, (0.0, 0.0, 0.067))],
            )
        ],
    ),
    # the steadying hand pins the wire (the pair frame is the wire's: its axis z, its free end at +z);
    # the tool hand's open blades straddle the wire 2.5 cm out from its centre (placed by a search on
    # the pair test: the scissors' hinge axis along the wire, the hands clear of each other; its
    # neighbours 30 degrees either way about the wire pass too)
    "stabilize_and_operate": PairRecipe(
        placements={
            "right": PairPlacement(),
            "left": PairPlacement(object=1, pos=(-0.0703, 0.0064, 0.041), quat=(0.1135, -0.05, -0.9713, 0.203)),
        },
        bodies=[BodyRecipe(name="wire", mass=0.002, parts=[cylinder(0.002, 0.04)])],
        carried={"left": 0},
    ),
    # a tall can, the giver at its lower end, the receiver at its upper end from the other side
    "handover": PairRecipe(
        placements={
            "left": PairPlacement(pos=(0.0, 0.0, -0.075)),
            "right": PairPlacement(pos=(0.0, 0.0, 0.075), quat=FLIP_Z),
        },
        bodies=[BodyRecipe(name="can", mass=0.4, parts=[cylinder(0.033, 0.125)])],
    ),
}
