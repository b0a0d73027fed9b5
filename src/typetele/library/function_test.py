"""Function tests of non-grasp types: does the posture do its job in physics?

Each test puts the hand (under the simulator's PD, see :mod:`typetele.library.physics`) on a
driven wrist (three slide joints) in its own palm frame, builds the fixture the type is for
from the hand's own geometry (:func:`typetele.library.hand_frame.palm_axes`, the extent of
its collision geoms), closes the hand from stretch to the tested posture (gravity off while it
closes, as in the hold tests), then moves the wrist and measures the fixture:

- ``palm_press``: a spring-loaded plate facing the palm; the wrist pushes 3 cm along the
  palm's normal. The plate must go in at least 12 mm with the palm in contact, carrying at
  least a quarter of the push.
- ``index_poke``: a spring-loaded button (1.6 cm, 6 mm travel) standing 4 mm out of a panel (in a
  hole the fingertip fits), in line with the index fingertip; the wrist moves 1.6 cm along the
  index's last link. The button must go in at least 3 mm, touched by the index alone; no other
  finger and not the palm touches the panel.
- ``hook_pull``: a drawer (a slide with 3 N of friction) whose handle bar is the type's design
  object; the fingers close round it, then the wrist pulls 8 cm back along the fingers. The
  drawer must open at least 6 cm.
- ``edge_sweep``: a table under the hand's little-finger edge (gravity towards it) and a
  4 cm, 100 g block in front of the palm; the wrist sweeps 12 cm along the palm's normal. The
  block must slide at least 8 cm and stay on the table (not lifted more than 1 cm).
- ``palm_up_support``: gravity against the palm's normal (palm up) and a 20 cm, 0.4 kg plate
  resting on the palm; the wrist carries it 10 cm along the fingers and 5 cm up in 1 s, then
  holds. The plate must stay within 2 cm of where it sat on the palm, never held down on its top face.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import numpy.typing as npt

from typetele.library.hand_frame import PalmAxes, palm_axes
from typetele.library.hold_test import CLOSE_S, GRAVITY
from typetele.library.physics import PALM, HandPlacement, PhysicsScene, build_physics_scene
from typetele.library.schema import FIXED, ManipulationType, Part
from typetele.robots.hands import load_hand

if TYPE_CHECKING:
    from typetele.library.posture_scene import PostureScene

FloatArray = npt.NDArray[np.float64]
FIXTURE_RGBA = (0.55, 0.62, 0.72, 1.0)
SETTLE_S = 0.2
BUTTON_PROUD = 0.004  # m the button stands out of its panel
BUTTON_TRAVEL = 0.006  # m
BUTTON_PRESSED = 0.003  # m of travel that counts as a press


@dataclass
class FunctionResult:
    """Outcome of one function test.

    Attributes:
        test: the test's name (``palm_press``...).
        measures: what was measured, SI units (m, N), by name.
        problems: what failed, in words; empty when the type did its job.
        shortfall: how far the measures fall short of what the test needs, each as a fraction of its
            threshold, summed (0 when met); ranks failing postures (:mod:`typetele.library.refine`).
    """

    test: str
    measures: dict[str, float | list[str]] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    shortfall: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.problems

    def as_dict(self) -> dict[str, object]:
        def show(v):
            return round(v, 4) if isinstance(v, float) else v

        return {
            "test": self.test,
            "ok": self.ok,
            "measures": {k: show(v) for k, v in self.measures.items()},
            "problems": self.problems,
        }


# --------------------------------------------------------------------------- geometry of the hand


def hand_points(hand_name: str, q: FloatArray, bodies: str = "all", *, scene: PostureScene | None = None) -> FloatArray:
    """Corners of the collision geoms' boxes of the hand at posture ``q``, (n, 3) m palm frame.

    Args:
        bodies: ``all``, ``palm`` (bodies moved by no finger joint) or a finger name.
        scene: a posture scene of ``hand_name`` to pose (default: a new one; pass one when calling often).
    """
    from typetele.library.posture_scene import build_posture_scene

    scene = scene or build_posture_scene(hand_name)
    scene.pose(q)
    model, data = scene.model, scene.data
    finger_of: dict[int, str] = {}
    for finger in scene.hand.fingers:
        for body in scene.finger_bodies(finger):
            finger_of[body] = finger
    for b in range(model.nbody):  # tip bodies below a finger's last joint
        parent = int(model.body_parentid[b])
        if b not in finger_of and parent in finger_of:
            finger_of[b] = finger_of[parent]
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    points = []
    for g in range(model.ngeom):
        if not (model.geom_contype[g] or model.geom_conaffinity[g]):
            continue
        owner = finger_of.get(int(model.geom_bodyid[g]), PALM)
        if bodies != "all" and owner != bodies:
            continue
        centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        rot = data.geom_xmat[g].reshape(3, 3)
        points.extend(data.geom_xpos[g] + (centre + corners * half) @ rot.T)
    return np.array(points)


def _quat_z_to(direction: FloatArray) -> tuple[float, float, float, float]:
    quat = np.zeros(4)
    mujoco.mju_quatZ2Vec(quat, np.asarray(direction, dtype=float))
    return tuple(float(v) for v in quat)  # type: ignore[return-value]


def _frame_quat(x: FloatArray, y: FloatArray) -> tuple[float, float, float, float]:
    """Quaternion of the frame with axes x, y (orthonormalised), z = x cross y."""
    x = x / np.linalg.norm(x)
    y = y - y @ x * x
    y = y / np.linalg.norm(y)
    rot = np.stack([x, y, np.cross(x, y)], axis=1)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.reshape(9))
    return tuple(float(v) for v in quat)  # type: ignore[return-value]


# --------------------------------------------------------------------------- fixtures


@dataclass
class Fixture:
    """A test's fixture: how to build it into the scene, the parts to draw, and what to move."""

    build: Callable[[mujoco.MjSpec], None]
    parts: list[Part]
    motion: FloatArray  # (3,) m the wrist moves, palm frame
    motion_s: float
    gravity: FloatArray  # (3,) m/s^2 during the motion, palm frame
    hold_s: float = 0.3


def _slide_body(
    spec: mujoco.MjSpec,
    name: str,
    part: Part,
    axis: FloatArray,
    *,
    stiffness: float,
    damping: float,
    travel: tuple[float, float],
    friction: float = 0.0,
    mass: float = 0.1,
) -> None:
    from typetele.library.physics import add_solid

    body = spec.worldbody.add_body(name=name)
    body.add_joint(
        name=f"{name}_slide",
        type=mujoco.mjtJoint.mjJNT_SLIDE,
        axis=list(axis),
        pos=list(part.pos),
        stiffness=stiffness,
        damping=damping,
        range=list(travel),
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        frictionloss=friction,
    )
    add_solid(body, part, mass=mass, rgba=FIXTURE_RGBA, name=name, condim=4)


def _static(spec: mujoco.MjSpec, name: str, part: Part) -> None:
    from typetele.library.physics import add_solid

    add_solid(spec.worldbody, part, mass=0.0, rgba=FIXTURE_RGBA, name=name, condim=4)


def _press_fixture(hand_name: str, q: FloatArray, axes: PalmAxes) -> Fixture:
    n = axes.normal
    front = float(hand_points(hand_name, q).dot(n).max())
    palm = hand_points(hand_name, q, "palm")
    centre = palm.mean(axis=0)
    centre = centre + (front + 0.01 + 0.006 - centre @ n) * n  # the plate's mid-plane, 1 cm in front
    plate = Part(shape="box", size=(0.1, 0.1, 0.006), pos=tuple(centre), quat=_frame_quat(axes.fingers, axes.thumb))

    def build(spec):
        _slide_body(spec, "surface", plate, n, stiffness=400.0, damping=20.0, travel=(-0.001, 0.04), mass=0.3)

    return Fixture(build, [plate], motion=0.03 * n, motion_s=1.0, gravity=np.zeros(3))


def _index_direction(hand_name: str, q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The index fingertip (3,) and the direction of its last link at ``q``."""
    hand = load_hand(hand_name)
    data = mujoco.MjData(hand.model)
    data.qpos[:] = q
    mujoco.mj_kinematics(hand.model, data)
    k = hand.fingers.index("index")
    tip = data.site_xpos[hand.tip_site_ids[k]].copy()
    last = hand.model.joint(hand.joint_names[hand.finger_joints["index"][-1]]).id
    along = tip - data.xanchor[last]
    along -= along @ data.xaxis[last] * data.xaxis[last]
    return tip, along / np.linalg.norm(along)


def _poke_fixture(hand_name: str, q: FloatArray, axes: PalmAxes) -> Fixture:
    tip, d = _index_direction(hand_name, q)
    index_reach = float(hand_points(hand_name, q, "index").dot(d).max())
    face = index_reach + 0.005  # the button's face, 5 mm beyond the fingertip
    base = tip + (face - tip @ d) * d
    button = Part(shape="box", size=(0.008, 0.008, 0.005), pos=tuple(base + 0.005 * d), quat=_quat_z_to(d))
    # the panel's face is 4 mm behind the button's (a finger as long as the index meets it); the
    # button sits in a 3.6 cm square hole, the panel is the four plates round it
    quat = _quat_z_to(d)
    frame = np.zeros(9)
    mujoco.mju_quat2Mat(frame, np.asarray(quat))
    u, v = frame.reshape(3, 3)[:, 0], frame.reshape(3, 3)[:, 1]
    centre = base + (BUTTON_PROUD + 0.005) * d
    hole, half = 0.018, 0.12  # the hole takes the whole fingertip (2 x 3 cm)
    side = (half - hole) / 2
    plates = [
        Part(shape="box", size=(side, half, 0.005), pos=tuple(centre + sign * (hole + side) * u), quat=quat)
        for sign in (-1.0, 1.0)
    ] + [
        Part(shape="box", size=(hole, side, 0.005), pos=tuple(centre + sign * (hole + side) * v), quat=quat)
        for sign in (-1.0, 1.0)
    ]

    def build(spec):
        _slide_body(spec, "button", button, d, stiffness=150.0, damping=2.0, travel=(-0.0005, BUTTON_TRAVEL), mass=0.01)
        for k, plate in enumerate(plates):
            _static(spec, f"panel{k}", plate)

    return Fixture(build, [button, *plates], motion=0.016 * d, motion_s=0.8, gravity=np.zeros(3))


def hook_bar(hand_name: str, contract: FloatArray, axes: PalmAxes, hooking: Sequence[str]) -> Part:
    """A 12 mm handle bar inside the hook the ``hooking`` fingers make at ``contract``: across them,
    half-way between each one's middle joint and its tip."""
    hand = load_hand(hand_name)
    data = mujoco.MjData(hand.model)
    data.qpos[:] = contract
    mujoco.mj_kinematics(hand.model, data)
    points = []
    for finger in hooking:
        chain = hand.finger_joints[finger]
        middle = hand.model.joint(hand.joint_names[chain[-2]]).id
        tip = data.site_xpos[hand.tip_site_ids[hand.fingers.index(finger)]]
        points.append(0.5 * (data.xanchor[middle] + tip))
    centre = np.mean(points, axis=0)
    across = np.array([p @ axes.thumb for p in points])
    half = 0.5 * float(across.max() - across.min()) + 0.03
    return Part(shape="cylinder", size=(0.006, half), pos=tuple(centre), quat=_quat_z_to(axes.thumb))


def _hook_fixture(kind: ManipulationType, hand_name: str, contract: FloatArray, axes: PalmAxes) -> Fixture:
    hand = load_hand(hand_name)
    role = kind.role_for(hand.spec.side)
    hooking = [f for f in hand.fingers if f != "thumb" and role.human_finger(f) != FIXED]
    bar = hook_bar(hand_name, contract, axes, hooking)
    obj = bar
    pull = -axes.fingers
    half_len = obj.size[1] if obj.shape in ("cylinder", "capsule") else 0.06
    axis_dir = np.zeros(3)
    mujoco.mju_rotVecQuat(axis_dir, np.array([0.0, 0.0, 1.0]), np.asarray(obj.quat, dtype=float))
    # the drawer's face stands beyond the curled fingers, from the bar's level away from the palm
    # (a hand that does not hook passes over the bar without meeting it)
    front_at = np.asarray(obj.pos) + axes.normal * 0.05 + axes.fingers * 0.045
    front = Part(
        shape="box", size=(0.005, half_len + 0.02, 0.05), pos=tuple(front_at), quat=_frame_quat(axes.fingers, axis_dir)
    )
    posts = [
        Part(
            shape="capsule",
            size=(0.004, 0.0225),
            pos=tuple(np.asarray(obj.pos) + s * (half_len - 0.006) * axis_dir + axes.fingers * 0.0225),
            quat=_quat_z_to(axes.fingers),
        )
        for s in (-1.0, 1.0)
    ]

    def build(spec):
        from typetele.library.physics import add_solid

        body = spec.worldbody.add_body(name="drawer")
        body.add_joint(
            name="drawer_slide",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=list(pull),
            range=[-0.001, 0.2],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            frictionloss=3.0,
            damping=5.0,
        )
        for k, part in enumerate([bar, front, *posts]):
            add_solid(body, part, mass=0.3 if k == 1 else 0.02, rgba=FIXTURE_RGBA, name=f"drawer{k}", condim=4)

    return Fixture(build, [bar, front, *posts], motion=0.08 * pull, motion_s=1.0, gravity=np.zeros(3))


def _sweep_fixture(hand_name: str, q: FloatArray, axes: PalmAxes) -> Fixture:
    points = hand_points(hand_name, q)
    edge = -axes.thumb  # the little-finger edge goes down onto the table
    table_at = float(points.dot(edge).max()) + 0.002
    n = axes.normal
    front = float(points.dot(n).max())
    centre = points.mean(axis=0)
    table_centre = centre + (table_at + 0.01 - centre @ edge) * edge + 0.08 * n
    table = Part(shape="box", size=(0.25, 0.25, 0.01), pos=tuple(table_centre), quat=_frame_quat(axes.fingers, n))
    palm = hand_points(hand_name, q, "palm").mean(axis=0)
    block_at = palm + (front + 0.02 + 0.02 - palm @ n) * n
    block_at = block_at + (table_at - 0.02 - block_at @ edge) * edge  # resting on the table
    block = Part(shape="box", size=(0.02, 0.02, 0.02), pos=tuple(block_at), quat=_frame_quat(axes.fingers, n))

    def build(spec):
        from typetele.library.physics import add_solid

        _static(spec, "table", table)
        body = spec.worldbody.add_body(name="block")
        body.add_freejoint(name="block_free")
        add_solid(
            body, block, mass=0.1, rgba=(0.95, 0.62, 0.2, 1.0), name="block", condim=4, friction=[0.4, 0.005, 0.0001]
        )

    return Fixture(build, [table, block], motion=0.12 * n, motion_s=1.2, gravity=GRAVITY * edge)


def _support_fixture(hand_name: str, q: FloatArray, axes: PalmAxes) -> Fixture:
    n = axes.normal
    palm = hand_points(hand_name, q, "palm")
    front = float(hand_points(hand_name, q).dot(n).max())  # the plate rests on whatever stands highest
    centre = palm.mean(axis=0)
    centre = centre + (front + 0.006 + 0.001 - centre @ n) * n + 0.03 * axes.fingers
    plate = Part(shape="cylinder", size=(0.1, 0.006), pos=tuple(centre), quat=_quat_z_to(n))

    def build(spec):
        from typetele.library.physics import add_solid

        body = spec.worldbody.add_body(name="plate")
        body.add_freejoint(name="plate_free")
        add_solid(body, plate, mass=0.4, rgba=(0.95, 0.62, 0.2, 1.0), name="plate", condim=4)

    return Fixture(build, [plate], motion=0.1 * axes.fingers + 0.05 * n, motion_s=1.0, gravity=-GRAVITY * n, hold_s=0.5)


def function_fixture(kind: ManipulationType, hand_name: str, q: FloatArray, stretch: FloatArray) -> Fixture:
    """The fixture of ``kind``'s function test for ``hand_name`` at its tested posture ``q``."""
    assert kind.function is not None
    axes = palm_axes(hand_name)
    test = kind.function.test
    if test == "palm_press":
        return _press_fixture(hand_name, q, axes)
    if test == "index_poke":
        return _poke_fixture(hand_name, q, axes)
    if test == "hook_pull":
        return _hook_fixture(kind, hand_name, q, axes)
    if test == "edge_sweep":
        return _sweep_fixture(hand_name, q, axes)
    if test == "palm_up_support":
        return _support_fixture(hand_name, q, axes)
    raise ValueError(f"unknown function test {test!r}")


def function_fixture_parts(kind: ManipulationType, hand_name: str, library_vectors=None) -> list[Part]:
    """The fixture's parts (palm frame) for a picture of ``kind`` on ``hand_name``."""
    from typetele.library import TypeLibrary

    vectors = (library_vectors or TypeLibrary.load().vectors)(kind.id, hand_name)
    q = vectors.contract if kind.function.posture == "contract" else vectors.stretch  # type: ignore[union-attr]
    return function_fixture(kind, hand_name, q, vectors.stretch).parts


# --------------------------------------------------------------------------- running


def _joint_pos(scene: PhysicsScene, joint: str) -> float:
    return float(scene.data.qpos[scene.model.joint(joint).qposadr[0]])


def _body_pos(scene: PhysicsScene, body: str) -> FloatArray:
    return scene.data.xipos[scene.model.body(body).id].copy()


def _touching(scene: PhysicsScene, body: str) -> set[str]:
    return {label for _, label in scene.touching(scene.model.body(body).id)}


def _move(scene: PhysicsScene, motion: FloatArray, seconds: float, watch: Callable[[], None] | None = None) -> None:
    steps = max(1, round(seconds / scene.model.opt.timestep))
    for k in range(1, steps + 1):
        s = k / steps
        scene.command_wrist(0, motion * (s * s * (3.0 - 2.0 * s)))
        mujoco.mj_step(scene.model, scene.data)
        if watch is not None and k % 10 == 0:
            watch()


def function_test(
    kind: ManipulationType,
    hand_name: str,
    stretch: FloatArray,
    contract: FloatArray,
    *,
    fixture_from: FloatArray | None = None,
) -> FunctionResult:
    """Run ``kind``'s function test on ``hand_name`` with its stretch/contract postures (rad).

    Args:
        fixture_from: the posture (rad) the fixture is placed for (default: the tested one); a
            posture that is not the type's own can be tried against the type's fixture this way.
    """
    if kind.function is None:
        raise ValueError(f"{kind.id} has no function test")
    test = kind.function.test
    tested = contract if kind.function.posture == "contract" else stretch
    fixture = function_fixture(kind, hand_name, tested if fixture_from is None else fixture_from, stretch)
    scene = build_physics_scene([HandPlacement(hand_name, movable=True)], extras=fixture.build)
    result = FunctionResult(test)
    scene.reset([stretch])
    start = stretch if test == "palm_up_support" else tested  # the hook starts hooked round its handle
    scene.reset([start])
    if test == "palm_up_support":
        scene.set_gravity(fixture.gravity)
    scene.ramp([start], [tested], CLOSE_S if start is not tested else 0.01)
    scene.step(SETTLE_S)
    scene.set_gravity(fixture.gravity)
    axes = palm_axes(hand_name)
    if test == "palm_press":
        _run_press(scene, fixture, axes, result)
    elif test == "index_poke":
        _run_poke(scene, fixture, hand_name, tested, result)
    elif test == "hook_pull":
        _run_hook(scene, fixture, result)
    elif test == "edge_sweep":
        _run_sweep(scene, fixture, axes, result)
    else:
        _run_support(scene, fixture, axes, result)
    return result


def _short(measured: float, needed: float) -> float:
    """How far ``measured`` falls short of ``needed``, as a fraction of it (0 when met)."""
    return max(0.0, needed - measured) / needed


def _run_press(scene, fixture, axes, result) -> None:
    shares: list[float] = []

    def watch():
        forces = scene.hand_force_on(scene.model.body("surface").id)
        total = sum(forces.values())
        if total > 1.0:
            shares.append(sum(f for (_, label), f in forces.items() if label == PALM) / total)

    _move(scene, fixture.motion, fixture.motion_s, watch)
    scene.step(fixture.hold_s)
    pressed = _joint_pos(scene, "surface_slide")
    share = float(np.mean(shares[-10:])) if shares else 0.0
    result.measures.update(pressed_m=pressed, palm_share=share, touching=sorted(_touching(scene, "surface")))
    result.shortfall = _short(pressed, 0.012) + _short(share, 0.25)
    if pressed < 0.012:
        result.problems.append(f"the surface went in {pressed * 1000:.0f} mm (needs 12)")
    if share < 0.25:
        result.problems.append(f"the palm carries {share:.0%} of the push (needs 25%)")


def _run_poke(scene, fixture, hand_name, tested, result) -> None:
    seen_button: set[str] = set()
    seen_panel: set[str] = set()

    def watch():
        seen_button.update(_touching(scene, "button"))
        seen_panel.update(label for _, label in scene.touching(_geoms_of(scene, "panel")))

    _move(scene, fixture.motion, fixture.motion_s, watch)
    scene.step(fixture.hold_s)
    watch()
    pressed = _joint_pos(scene, "button_slide")
    result.measures.update(
        pressed_m=pressed, button_touched_by=sorted(seen_button), panel_touched_by=sorted(seen_panel)
    )
    result.shortfall = _short(pressed, BUTTON_PRESSED) + len(seen_button - {"index"}) + len(seen_panel - {"index"})
    if pressed < BUTTON_PRESSED:
        result.problems.append(f"the button went in {pressed * 1000:.1f} mm (needs {BUTTON_PRESSED * 1000:.0f})")
    if seen_button - {"index"}:
        result.problems.append(f"the button was touched by {sorted(seen_button - {'index'})}, not the index alone")
    if seen_panel - {"index"}:
        result.problems.append(f"the panel was touched by {sorted(seen_panel - {'index'})}")


def _geoms_of(scene: PhysicsScene, prefix: str) -> set[int]:
    return {g for g in range(scene.model.ngeom) if scene.model.geom(g).name.startswith(prefix)}


def _run_hook(scene, fixture, result) -> None:
    _move(scene, fixture.motion, fixture.motion_s)
    scene.step(fixture.hold_s)
    opened = _joint_pos(scene, "drawer_slide")
    result.measures.update(opened_m=opened, touching=sorted(_touching(scene, "drawer")))
    result.shortfall = _short(opened, 0.06)
    if opened < 0.06:
        result.problems.append(f"the drawer opened {opened * 1000:.0f} mm of the 80 pulled (needs 60)")


def _run_sweep(scene, fixture, axes, result) -> None:
    before = _body_pos(scene, "block")
    lifted = 0.0
    edge = -axes.thumb

    def watch():
        nonlocal lifted
        lifted = max(lifted, float((before - _body_pos(scene, "block")) @ edge))

    _move(scene, fixture.motion, fixture.motion_s, watch)
    scene.step(fixture.hold_s)
    moved = float((_body_pos(scene, "block") - before) @ axes.normal)
    result.measures.update(swept_m=moved, lifted_m=lifted)
    result.shortfall = _short(moved, 0.08) + max(0.0, lifted - 0.01) / 0.01
    if moved < 0.08:
        result.problems.append(f"the block slid {moved * 1000:.0f} mm of the 120 swept (needs 80)")
    if lifted > 0.01:
        result.problems.append(f"the block left the table by {lifted * 1000:.0f} mm")


def on_top_face(point: FloatArray, centre: FloatArray, axis: FloatArray, half_thickness: float,
                normal: FloatArray) -> bool:
    """Whether ``point`` (3,) m lies on the top face of a plate centred at ``centre`` whose own axis is
    ``axis`` (either sign), the face away from a palm that faces ``normal``. Measured along the plate's
    axis as it lies, not the palm's: on a tilted plate the underside of its raised rim stands higher
    than the centre along the palm's normal, and is still underneath."""
    up = axis if axis @ normal >= 0.0 else -axis
    return bool((np.asarray(point) - centre) @ up > half_thickness - 0.001)


def _run_support(scene, fixture, axes, result) -> None:
    scene.step(0.2)
    palm = scene.hands[0].palm_body

    def relative() -> FloatArray:
        return _body_pos(scene, "plate") - scene.data.xpos[palm]

    start = relative()
    worst = 0.0
    from_above: set[str] = set()
    plate = scene.model.body("plate").id
    plate_geom = int(np.flatnonzero(scene.model.geom_bodyid == plate)[0])
    half_thickness = fixture.parts[0].size[1]

    def watch():
        nonlocal worst
        worst = max(worst, float(np.linalg.norm(relative() - start)))
        centre = _body_pos(scene, "plate")
        axis = scene.data.geom_xmat[plate_geom].reshape(3, 3)[:, 2]
        for c in scene.data.contact[: scene.data.ncon]:
            b1, b2 = int(scene.model.geom_bodyid[c.geom1]), int(scene.model.geom_bodyid[c.geom2])
            if plate in (b1, b2) and on_top_face(c.pos, centre, axis, half_thickness, axes.normal):
                other = b2 if b1 == plate else b1
                from_above.add(scene.hands[0].labels.get(other, "?"))

    _move(scene, fixture.motion, fixture.motion_s, watch)
    for _ in range(int(fixture.hold_s / 0.02)):
        scene.step(0.02)
        watch()
    result.measures.update(moved_m=worst, touched_from_above_by=sorted(from_above))
    result.shortfall = max(0.0, worst - 0.02) / 0.02 + len(from_above)
    if worst > 0.02:
        result.problems.append(f"the plate moved {worst * 1000:.0f} mm on the palm (max 20)")
    if from_above:
        result.problems.append(f"the plate is held from above by {sorted(from_above)}, not carried from below")
