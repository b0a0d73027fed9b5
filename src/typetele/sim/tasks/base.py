"""What a task is: a scene addition, a seeded reset, a success check and a scripted solution."""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field

import mujoco
import numpy as np
import numpy.typing as npt

from typetele.control.rotations import quat_from_matrix, quat_from_rotvec, quat_mul, quat_to_matrix, rotate
from typetele.devices.robot import Pose
from typetele.library import TypeLibrary
from typetele.robots.fingers import Side

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class HandGoal:
    """A hand's posture: the type's stretch-contract interpolation at ``closure`` (0 open .. 1 closed).

    ``fingers`` overrides the closure of single robot fingers (``{"thumb": 0.4}``), as the
    interpolation mapping does when the operator's fingers close by different amounts.
    """

    type_id: str
    closure: float
    fingers: Mapping[str, float] = field(default_factory=dict)

    def ratio(self, finger: str) -> float:
        """Closure of robot finger ``finger``, clipped to [0, 1]."""
        return float(np.clip(self.fingers.get(finger, self.closure), 0.0, 1.0))


@dataclass(frozen=True)
class Phase:
    """One step of a scripted solution.

    Attributes:
        name: what happens.
        duration: how long the phase lasts, s (wrist targets are posted all along).
        wrist: side -> palm target ``world_T_palm``; a side left out keeps its last target.
        hand: side -> posture goal, reached by a linear ramp over the phase.
        glide: the wrist targets move there along a minimum-jerk path over the phase (a slow,
            steady motion such as a pour) instead of being posted at once (a person's hand,
            the scripted operator's, always glides).
    """

    name: str
    duration: float
    wrist: dict[Side, Pose] = field(default_factory=dict)
    hand: dict[Side, HandGoal] = field(default_factory=dict)
    glide: bool = False


class Task(ABC):
    """A task of the paper as a simulation scene.

    Subclasses set ``name``, ``title``, ``description`` and ``type_ids`` and implement
    :meth:`build`, :meth:`reset`, :meth:`success` and :meth:`solution`.
    """

    name: str = ""
    title: str = ""
    description: str = ""
    #: the manipulation types the scripted solution uses, per side
    type_ids: dict[Side, tuple[str, ...]] = {}  # noqa: RUF012
    #: simulated seconds the scripted solution may take at most
    time_limit: float = 30.0

    def __init__(self) -> None:
        self.layout: dict[str, FloatArray] = {}
        #: the robot hand family the solution is played with (set by whoever builds the world)
        self.hand_family = "leap"

    @abstractmethod
    def build(self, spec: mujoco.MjSpec) -> None:
        """Add the task's objects to the scene spec."""

    @abstractmethod
    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        """Place the objects (jittered by ``rng``) and record their nominal poses in ``self.layout``."""

    @abstractmethod
    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        """Whether the task is done, from the simulation state alone."""

    @abstractmethod
    def solution(self) -> list[Phase]:
        """A scripted sequence of wrist poses and type postures that completes the task."""

    def tick(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:  # noqa: B027  (optional)
        """The scene's own mechanisms, run after every servo period (a pump, paper the blades cut)."""

    def info(self) -> dict[str, object]:
        return {"name": self.name, "title": self.title, "description": self.description,
                "types": {s: list(t) for s, t in self.type_ids.items()}}


# ------------------------------------------------------------------------ helpers for task modules


def set_free_pose(model: mujoco.MjModel, data: mujoco.MjData, joint: str, pos: FloatArray,
                  quat: FloatArray = (1.0, 0.0, 0.0, 0.0)) -> None:
    """Put the free joint ``joint`` at ``pos`` (3,) m, ``quat`` (4,) wxyz, at rest."""
    j = model.joint(joint)
    data.qpos[j.qposadr[0] : j.qposadr[0] + 7] = [*pos, *quat]
    data.qvel[j.dofadr[0] : j.dofadr[0] + 6] = 0.0


def body_pos(model: mujoco.MjModel, data: mujoco.MjData, body: str) -> FloatArray:
    """World position of ``body``, (3,) m."""
    return data.xpos[model.body(body).id].copy()


#: an object slower than this is at rest, m/s
REST_SPEED = 0.03


def body_speed(model: mujoco.MjModel, data: mujoco.MjData, body: str) -> float:
    """Linear speed of the free body ``body``'s origin, m/s."""
    dof = model.jnt_dofadr[model.body(body).jntadr[0]]
    return float(np.linalg.norm(data.qvel[dof : dof + 3]))


def hand_geoms(model: mujoco.MjModel, *sides: Side) -> np.ndarray:
    """Ids of the collision geoms of the ``sides`` hands (default both)."""
    return np.concatenate([body_subtree_geoms(model, f"{s}/hand_") for s in (sides or ("left", "right"))])


def at_rest_in(model: mujoco.MjModel, data: mujoco.MjData, body: str, center: FloatArray, half: FloatArray,
               hands: np.ndarray) -> bool:
    """Whether ``body`` lies in the box ``center +- half`` (world, m), at rest, touched by none of ``hands``.

    A placed object is done when it is in its goal, still, and the hand has let go of it.
    """
    return (in_box(body_pos(model, data, body), center, half) and body_speed(model, data, body) < REST_SPEED
            and not touching(model, data, body, hands))


def in_box(point: FloatArray, center: FloatArray, half: FloatArray) -> bool:
    """Whether ``point`` lies in the axis-aligned box ``center +- half``."""
    return bool(np.all(np.abs(np.asarray(point) - np.asarray(center)) <= np.asarray(half)))


def add_basket(spec: mujoco.MjSpec, name: str, pos: FloatArray, inner: FloatArray, *,
               wall: float = 0.008, rgba: FloatArray = (0.55, 0.38, 0.22, 1.0)) -> None:
    """A static open box: ``inner`` (3,) m = inner half sizes (x, y, height/2); ``pos`` = floor centre."""
    hx, hy, hz = inner
    body = spec.worldbody.add_body(name=name, pos=pos)
    box = mujoco.mjtGeom.mjGEOM_BOX
    body.add_geom(name=f"{name}_floor", type=box, size=[hx + wall, hy + wall, wall / 2], pos=[0, 0, wall / 2],
                  rgba=rgba)
    for i, (sx, sy, size) in enumerate([(1, 0, [wall / 2, hy + wall, hz]), (-1, 0, [wall / 2, hy + wall, hz]),
                                        (0, 1, [hx, wall / 2, hz]), (0, -1, [hx, wall / 2, hz])]):
        body.add_geom(name=f"{name}_wall{i}", type=box, size=size,
                      pos=[sx * (hx + wall / 2), sy * (hy + wall / 2), wall + hz], rgba=rgba)


def add_free_body(spec: mujoco.MjSpec, name: str, *, pos: FloatArray = (0, 0, 0)) -> mujoco.MjsBody:
    """A body with a free joint called ``name`` (its geoms are added by the caller)."""
    body = spec.worldbody.add_body(name=name, pos=pos)
    body.add_freejoint(name=name)
    return body


def body_subtree_geoms(model: mujoco.MjModel, body_prefix: str) -> np.ndarray:
    """Ids of the collision geoms on bodies whose names start with ``body_prefix``."""
    bodies = [b for b in range(model.nbody) if model.body(b).name.startswith(body_prefix)]
    mask = np.isin(model.geom_bodyid, bodies) & ((model.geom_contype != 0) | (model.geom_conaffinity != 0))
    return np.flatnonzero(mask)


def touching(model: mujoco.MjModel, data: mujoco.MjData, body: str, geoms: np.ndarray) -> bool:
    """Whether body ``body`` is in contact with any of ``geoms``."""
    bid = model.body(body).id
    contacts = data.contact[: data.ncon]
    if data.ncon == 0:
        return False
    g1, g2 = contacts.geom1, contacts.geom2
    b1, b2 = model.geom_bodyid[g1], model.geom_bodyid[g2]
    hit = ((b1 == bid) & np.isin(g2, geoms)) | ((b2 == bid) & np.isin(g1, geoms))
    return bool(np.any(hit))


def hinge_angle(model: mujoco.MjModel, data: mujoco.MjData, joint: str) -> float:
    """Angle of hinge ``joint``, rad."""
    return float(data.qpos[model.joint(joint).qposadr[0]])


def palm_down(pos: FloatArray, yaw: float = 0.0) -> Pose:
    """A palm pose at ``pos`` facing down, fingers along world +x turned by ``yaw`` rad about z."""
    return Pose(pos, [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


#: Where an idle hand waits, out of the other hand's way (world_T_palm, palm down).
PARK_LEFT = Pose(np.array([0.20, 0.50, 1.05]), np.array([1.0, 0.0, 0.0, 0.0]))
PARK_RIGHT = Pose(np.array([0.20, -0.50, 1.05]), np.array([1.0, 0.0, 0.0, 0.0]))

#: Palm-frame offset from the palm origin to where a top-down grasp holds its object (right hand);
#: the left hand's is the mirror image (y negated).
GRASP_OFFSET_RIGHT = np.array([0.05, -0.045, 0.0])


def grasp_offset(side: Side) -> FloatArray:
    o = GRASP_OFFSET_RIGHT.copy()
    if side == "left":
        o[1] = -o[1]
    return o


def pick_and_place(side: Side, obj: FloatArray, place: FloatArray, type_id: str, *, height: float,
                   clearance: float = 0.16, closure: float = 1.0, prefix: str = "") -> list[Phase]:
    """Top-down grasp of the object at ``obj``, carried to above ``place`` and released (world, m)."""
    off = grasp_offset(side)
    lift = max(obj[2], place[2]) + clearance
    return [
        Phase(f"{prefix}reach above", 2.0, {side: palm_down(obj - off + np.array([0, 0, height + 0.12]))},
              {side: HandGoal(type_id, 0.0)}),
        Phase(f"{prefix}descend", 1.2, {side: palm_down(obj - off + np.array([0, 0, height]))}),
        Phase(f"{prefix}close ({type_id})", 1.0, {}, {side: HandGoal(type_id, closure)}),
        Phase(f"{prefix}lift", 1.5, {side: palm_down(np.r_[obj[:2] - off[:2], lift])}),
        Phase(f"{prefix}carry", 2.5, {side: palm_down(np.r_[place[:2] - off[:2], lift])}),
        Phase(f"{prefix}release", 1.0, {}, {side: HandGoal(type_id, 0.0)}),
    ]


# ------------------------------------------------------------------------ grasps from the type library


@functools.lru_cache(maxsize=1)
def _library() -> TypeLibrary:
    return TypeLibrary.load()


def design_object(type_id: str, side: Side, index: int = 0):  # the library's RepresentativeObject
    """Design object ``index`` of ``type_id`` for the ``side`` hand's role, as the library gives it.

    Its ``pos``/``quat`` are in the right palm frame (see :func:`design_pose` for the left hand's).
    """
    kind = _library().get(type_id)
    role = kind.role_for(side) if side in kind.hand_roles else next(iter(kind.roles.values()))
    return role.objects[index]


def design_pose(type_id: str, side: Side, index: int = 0) -> Pose:
    """``palm_T_object`` of design object ``index`` of ``type_id`` for the ``side`` hand.

    The library gives design objects in the right palm frame; the left hand's is the
    mirror image (y -> -y), which maps a rotation R to S R S with S = diag(1, -1, 1).
    """
    obj = design_object(type_id, side, index)
    pos, quat = np.array(obj.pos, dtype=np.float64), np.array(obj.quat, dtype=np.float64)
    if side == "left":
        pos[1] = -pos[1]
        quat = quat * np.array([1.0, -1.0, 1.0, -1.0])
    return Pose(pos, quat)


def grasp_palm(world_T_object: Pose, type_id: str, side: Side, index: int = 0, *,
               shift: FloatArray = (0.0, 0.0, 0.0)) -> Pose:
    """``world_T_palm`` that puts the object where the type's design object sits in the palm.

    ``world_T_object`` gives the frame of the object that should coincide with the
    design object's frame (for a cylinder: its axis along z). ``shift`` (3,) m moves
    the design object in the palm frame (an object smaller or larger than designed).
    """
    palm_T_obj = design_pose(type_id, side, index)
    palm_T_obj = Pose(palm_T_obj.pos + np.asarray(shift, dtype=np.float64), palm_T_obj.quat)
    return world_T_object.compose(palm_T_obj.inverse())


def backed_off(palm: Pose, distance: float, direction: FloatArray = (0.0, 0.0, 1.0)) -> Pose:
    """``palm`` moved ``distance`` m along ``direction`` given in the palm frame (default: the back of the hand)."""
    return Pose(palm.pos + rotate(palm.quat, np.asarray(direction, dtype=np.float64)) * distance, palm.quat)


def moved(palm: Pose, delta: FloatArray) -> Pose:
    """``palm`` translated by ``delta`` (3,) m in the world frame."""
    return Pose(palm.pos + np.asarray(delta, dtype=np.float64), palm.quat)


def rotated(pose: Pose, rotvec: FloatArray, *, about: FloatArray | None = None) -> Pose:
    """``pose`` turned by the world-frame rotation vector ``rotvec`` (rad) about point ``about`` (default its own)."""
    q = quat_from_rotvec(np.asarray(rotvec, dtype=np.float64))
    centre = pose.pos if about is None else np.asarray(about, dtype=np.float64)
    return Pose(centre + rotate(q, pose.pos - centre), quat_mul(q, pose.quat))


def frame(x: FloatArray, z: FloatArray, pos: FloatArray = (0.0, 0.0, 0.0)) -> Pose:
    """A pose at ``pos`` whose x axis is along ``x`` and z axis along ``z`` (orthogonalised), world frame."""
    z = np.asarray(z, dtype=np.float64) / np.linalg.norm(z)
    x = np.asarray(x, dtype=np.float64)
    x = x - z * (x @ z)
    x /= np.linalg.norm(x)
    return Pose(np.asarray(pos, dtype=np.float64), quat_from_matrix(np.stack([x, np.cross(z, x), z], axis=1)))


def grasp_and_place(side: Side, world_T_object: Pose, type_id: str, *, place: FloatArray | None = None,
                    shift: FloatArray = (0.0, 0.0, 0.0), index: int = 0, approach: HandGoal | None = None,
                    back_off: float = 0.10, back_dir: FloatArray = (0.0, 0.0, 1.0), lift: float = 0.18,
                    closure: float = 1.0, prefix: str = "", carry_s: float = 2.5) -> list[Phase]:
    """Reach, grasp with ``type_id`` (the object where the type's design object sits), lift, carry, release.

    Args:
        world_T_object: the object frame matched to the design object (see :func:`grasp_palm`).
        place: world point (3,) m the object is carried to (above it by nothing: give the drop height);
            ``None`` ends after the lift.
        shift: design-object shift in the palm frame, m (an object of another size than designed).
        approach: the hand's shape on the way in (default: the type's stretch).
        back_off: m the palm stays away along ``back_dir`` (palm frame) before the final approach.
        lift: m the palm rises after closing.
    """
    palm = grasp_palm(world_T_object, type_id, side, index, shift=shift)
    up = moved(palm, (0.0, 0.0, lift))
    opening = approach or HandGoal(type_id, 0.0)
    phases = [
        Phase(f"{prefix}reach", 2.0, {side: backed_off(palm, back_off, back_dir)}, {side: opening}),
        Phase(f"{prefix}approach", 1.2, {side: palm}),
        Phase(f"{prefix}close ({type_id})", 1.0, {}, {side: HandGoal(type_id, closure)}),
        Phase(f"{prefix}lift", 1.5, {side: up}),
    ]
    if place is not None:
        delta = np.asarray(place, dtype=np.float64) - world_T_object.pos
        delta[2] = max(delta[2], 0.0)
        carried = moved(palm, delta)
        phases += [
            Phase(f"{prefix}carry", carry_s, {side: Pose(np.r_[carried.pos[:2], max(up.pos[2], carried.pos[2])],
                                                         palm.quat)}),
            Phase(f"{prefix}lower", 0.8, {side: carried}),
            Phase(f"{prefix}release", 0.8, {}, {side: HandGoal(type_id, 0.0)}),
        ]
    return phases


def cylinder_grasp(pos: FloatArray, axis: FloatArray, type_id: str, side: Side, *, palm_normal: FloatArray,
                   fingers: FloatArray | None = None, index: int = 0,
                   shift: FloatArray = (0.0, 0.0, 0.0)) -> Pose:
    """``world_T_palm`` grasping the cylinder at ``pos`` along ``axis`` with the type's design cylinder.

    Of the palm poses that put the design cylinder on this one (a turn about the axis, and
    which way the axis runs), the one whose palm normal (palm -z, where the palm faces) is
    closest to ``palm_normal``, then whose fingers are closest to ``fingers``, is chosen.
    """
    axis = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    normal = np.asarray(palm_normal, dtype=np.float64)
    ref = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    base = frame(ref, axis, pos)
    best, best_score = None, -np.inf
    for flip in (0.0, np.pi):
        for angle in np.linspace(0.0, 2 * np.pi, 72, endpoint=False):
            q = quat_mul(base.quat, quat_mul(quat_from_rotvec([flip, 0.0, 0.0]), quat_from_rotvec([0.0, 0.0, angle])))
            palm = grasp_palm(Pose(base.pos, q), type_id, side, index, shift=shift)
            rot = quat_to_matrix(palm.quat)
            score = float(-rot[:, 2] @ normal)
            if fingers is not None:
                score += 0.1 * float(rot[:, 0] @ np.asarray(fingers, dtype=np.float64))
            if score > best_score + 1e-9:
                best, best_score = palm, score
    assert best is not None
    return best
