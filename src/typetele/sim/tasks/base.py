"""What a task is: a scene addition, a seeded reset, a success check and a scripted solution."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import mujoco
import numpy as np
import numpy.typing as npt

from typetele.devices.robot import Pose
from typetele.robots.fingers import Side

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class HandGoal:
    """A hand's posture: the type's stretch-contract interpolation at ``closure`` (0 open .. 1 closed)."""

    type_id: str
    closure: float


@dataclass(frozen=True)
class Phase:
    """One step of a scripted solution.

    Attributes:
        name: what happens.
        duration: how long the phase lasts, s (wrist targets are posted all along).
        wrist: side -> palm target ``world_T_palm``; a side left out keeps its last target.
        hand: side -> posture goal, reached by a linear ramp over the phase.
    """

    name: str
    duration: float
    wrist: dict[Side, Pose] = field(default_factory=dict)
    hand: dict[Side, HandGoal] = field(default_factory=dict)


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
