"""The registry of robot hands and how each one is built into a MuJoCo model.

A :class:`HandSpec` says where a hand's model comes from, which body is its palm
and which bodies end its fingers. :func:`load_hand` builds a :class:`HandModel`:
the compiled model re-posed so that its palm frame is the model's world frame, a
fingertip site ``tip_<finger>`` on every finger, and the joint names, limits and
finger-to-joint table that the rest of TypeTele reads.
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import numpy.typing as npt

from typetele.errors import ModelFileError, UnknownNameError
from typetele.robots import assets
from typetele.robots.fingers import Finger, Side
from typetele.robots.mirror import mirror_spec

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class HandSpec:
    """Static description of one robot hand.

    Attributes:
        name: registry key, e.g. ``"leap_right"``.
        family: hand family shared by its left and right versions (``"leap"``).
        side: ``"left"`` or ``"right"``.
        build: returns an uncompiled :class:`mujoco.MjSpec` of the hand.
        palm_body: the body whose frame is the palm (wrist) frame.
        finger_bodies: finger -> the body that ends it (the fingertip lives there).
        tip_sites: finger -> an existing site to use as fingertip, where the model has one.
        tip_offsets: finger -> fingertip position in its end body (m), where known
            from the source files; otherwise it is computed from the geometry.
        source: a short human-readable account of where the model comes from.
    """

    name: str
    family: str
    side: Side
    build: Callable[[], mujoco.MjSpec]
    palm_body: str
    finger_bodies: dict[Finger, str]
    tip_sites: dict[Finger, str] = field(default_factory=dict)
    tip_offsets: Callable[[], dict[Finger, FloatArray]] | None = None
    source: str = ""

    @property
    def fingers(self) -> tuple[Finger, ...]:
        return tuple(self.finger_bodies)


@dataclass(frozen=True, kw_only=True, eq=False)
class HandModel:
    """A compiled hand, palm frame = world frame.

    Attributes:
        spec: the hand's static description.
        model: compiled MuJoCo model (``nq`` = number of hand joints).
        joint_names: (n_joints,) in model order.
        joint_limits: (n_joints, 2) rad, lower and upper.
        finger_joints: finger -> indices into the joint vector.
        tip_site_ids: (n_fingers,) site ids of ``tip_<finger>``, in ``spec.fingers`` order.
    """

    spec: HandSpec
    model: mujoco.MjModel
    joint_names: tuple[str, ...]
    joint_limits: FloatArray
    finger_joints: dict[Finger, tuple[int, ...]]
    tip_site_ids: npt.NDArray[np.int64]

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def fingers(self) -> tuple[Finger, ...]:
        return self.spec.fingers

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def joint_index(self, joint: str) -> int:
        """Index of ``joint`` in the joint vector; unknown names list the valid ones."""
        try:
            return self.joint_names.index(joint)
        except ValueError:
            raise UnknownNameError(f"joint of {self.name}", joint, self.joint_names) from None

    def vector(self, posture: dict[str, float]) -> FloatArray:
        """(n_joints,) rad from a complete ``{joint name: angle}`` mapping."""
        missing = set(self.joint_names) - set(posture)
        if missing:
            raise UnknownNameError(f"posture joint set of {self.name} (missing)", sorted(missing)[0], self.joint_names)
        for joint in posture:
            self.joint_index(joint)
        return np.array([posture[j] for j in self.joint_names], dtype=np.float64)

    def mapping(self, q: FloatArray) -> dict[str, float]:
        """``{joint name: angle}`` from a (n_joints,) vector in rad."""
        return {j: float(v) for j, v in zip(self.joint_names, q, strict=True)}

    def clip(self, q: FloatArray) -> FloatArray:
        """Joint vector clipped to the limits."""
        return np.clip(q, self.joint_limits[:, 0], self.joint_limits[:, 1])


# --------------------------------------------------------------------------- builders


def _menagerie_builder(robot: str, filename: str) -> Callable[[], mujoco.MjSpec]:
    def build() -> mujoco.MjSpec:
        return mujoco.MjSpec.from_file(str(assets.menagerie_file(robot, filename)))

    return build


def _leap_left_builder() -> mujoco.MjSpec:
    """The menagerie's own left LEAP hand when present, else the mirrored right hand."""
    if assets.menagerie_has("leap_hand", "left_hand.xml"):
        spec = mujoco.MjSpec.from_file(str(assets.menagerie_file("leap_hand", "left_hand.xml")))
        if {b.name for b in spec.bodies} >= set(LEAP_FINGER_BODIES.values()) | {"palm"}:
            return spec
    return build_mirrored_leap_left()


def build_mirrored_leap_left() -> mujoco.MjSpec:
    """A left LEAP hand made by reflecting the menagerie's right hand (see :mod:`mirror`)."""
    spec = mujoco.MjSpec.from_file(str(assets.menagerie_file("leap_hand", "right_hand.xml")))
    return mirror_spec(spec, rename={"leap_rh": "leap_lh"})


def _urdf_builder(*parts: str) -> Callable[[], mujoco.MjSpec]:
    def build() -> mujoco.MjSpec:
        return mujoco.MjSpec.from_file(str(assets.asset_file(*parts)))

    return build


def _urdf_tip_offsets(*parts: str, tips: dict[Finger, str]) -> Callable[[], dict[Finger, FloatArray]]:
    """Fingertip offsets read from the fixed ``*_tip`` joints of a URDF."""

    def offsets() -> dict[Finger, FloatArray]:
        path: Path = assets.asset_file(*parts)
        root = ET.parse(path).getroot()
        joints = {j.get("name"): j for j in root.iter("joint")}
        result: dict[Finger, FloatArray] = {}
        for finger, joint_name in tips.items():
            joint = joints.get(joint_name)
            if joint is None:
                raise ModelFileError(f"{path}: no joint {joint_name!r} for the {finger} tip")
            origin = joint.find("origin")
            xyz = origin.get("xyz", "0 0 0") if origin is not None else "0 0 0"
            result[finger] = np.array([float(v) for v in xyz.split()])
        return result

    return offsets


# --------------------------------------------------------------------------- registry

LEAP_FINGER_BODIES: dict[Finger, str] = {"thumb": "th_ds", "index": "if_ds", "middle": "mf_ds", "ring": "rf_ds"}
_ALLEGRO_BODIES: dict[Finger, str] = {"thumb": "th_tip", "index": "ff_tip", "middle": "mf_tip", "ring": "rf_tip"}
_INSPIRE_BODIES: dict[Finger, str] = {
    "thumb": "thumb_distal",
    "index": "index_intermediate",
    "middle": "middle_intermediate",
    "ring": "ring_intermediate",
    "little": "pinky_intermediate",
}
_INSPIRE_TIP_JOINTS: dict[Finger, str] = {
    "thumb": "thumb_tip_joint",
    "index": "index_tip_joint",
    "middle": "middle_tip_joint",
    "ring": "ring_tip_joint",
    "little": "pinky_tip_joint",
}


def _shadow(side: Side) -> HandSpec:
    p = "rh" if side == "right" else "lh"
    return HandSpec(
        name=f"shadow_{side}",
        family="shadow",
        side=side,
        build=_menagerie_builder("shadow_hand", f"{side}_hand.xml"),
        palm_body=f"{p}_palm",
        finger_bodies={
            "thumb": f"{p}_thdistal",
            "index": f"{p}_ffdistal",
            "middle": f"{p}_mfdistal",
            "ring": f"{p}_rfdistal",
            "little": f"{p}_lfdistal",
        },
        source=f"mujoco-menagerie shadow_hand/{side}_hand.xml",
    )


def _allegro(side: Side) -> HandSpec:
    return HandSpec(
        name=f"allegro_{side}",
        family="allegro",
        side=side,
        build=_menagerie_builder("wonik_allegro", f"{side}_hand.xml"),
        palm_body="palm",
        finger_bodies=dict(_ALLEGRO_BODIES),
        tip_sites={f: b for f, b in _ALLEGRO_BODIES.items()},
        source=f"mujoco-menagerie wonik_allegro/{side}_hand.xml",
    )


def _inspire(side: Side) -> HandSpec:
    parts = ("dex-urdf", "inspire_hand", f"inspire_hand_{side}.urdf")
    return HandSpec(
        name=f"inspire_{side}",
        family="inspire",
        side=side,
        build=_urdf_builder(*parts),
        palm_body="world",
        finger_bodies=dict(_INSPIRE_BODIES),
        tip_offsets=_urdf_tip_offsets(*parts, tips=_INSPIRE_TIP_JOINTS),
        source=f"{assets.ENV_ASSETS}/{'/'.join(parts)}",
    )


HANDS: dict[str, HandSpec] = {
    "leap_right": HandSpec(
        name="leap_right",
        family="leap",
        side="right",
        build=_menagerie_builder("leap_hand", "right_hand.xml"),
        palm_body="palm",
        finger_bodies=dict(LEAP_FINGER_BODIES),
        source="mujoco-menagerie leap_hand/right_hand.xml",
    ),
    "leap_left": HandSpec(
        name="leap_left",
        family="leap",
        side="left",
        build=_leap_left_builder,
        palm_body="palm",
        finger_bodies=dict(LEAP_FINGER_BODIES),
        source="mujoco-menagerie leap_hand/left_hand.xml where present, else leap_right mirrored",
    ),
    "allegro_right": _allegro("right"),
    "allegro_left": _allegro("left"),
    "shadow_right": _shadow("right"),
    "shadow_left": _shadow("left"),
    "inspire_right": _inspire("right"),
    "inspire_left": _inspire("left"),
}


def hand_spec(name: str) -> HandSpec:
    """The registered :class:`HandSpec` called ``name``."""
    try:
        return HANDS[name]
    except KeyError:
        raise UnknownNameError("hand", name, HANDS) from None


# --------------------------------------------------------------------------- building


def _geom_points(model: mujoco.MjModel, geom_id: int) -> FloatArray:
    """Sample points of a geom in its body's frame (mesh vertices or box corners), (n, 3) m."""
    gtype = model.geom_type[geom_id]
    if gtype == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = model.geom_dataid[geom_id]
        start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        local = model.mesh_vert[start : start + count].astype(np.float64)
    else:
        half = model.geom_size[geom_id].copy()
        if gtype in (mujoco.mjtGeom.mjGEOM_SPHERE,):
            half = np.full(3, half[0])
        elif gtype in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
            half = np.array([half[0], half[0], half[1] + (half[0] if gtype == mujoco.mjtGeom.mjGEOM_CAPSULE else 0)])
        corners = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
        local = corners * half
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.geom_quat[geom_id])
    return local @ rot.reshape(3, 3).T + model.geom_pos[geom_id]


def _geometric_tip(model: mujoco.MjModel, body: str) -> FloatArray:
    """Fingertip point of an end body: the centre of its geometry's far end, (3,) m.

    The finger's direction is taken from the body origin (its joint) towards the
    centroid of its geometry; the tip is the centroid of the points within 3 mm
    of the farthest extent along that direction.
    """
    body_id = model.body(body).id
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body_id]
    if not geoms:
        raise ModelFileError(f"finger body {body!r} has no geometry to place a fingertip on")
    points = np.vstack([_geom_points(model, g) for g in geoms])
    direction = points.mean(axis=0)
    direction /= np.linalg.norm(direction)
    along = points @ direction
    far = points[along > along.max() - 0.003]
    tip = far.mean(axis=0)
    # keep the tip on the far face, centred across the finger
    return tip


def _world_T_body(model: mujoco.MjModel, body: str) -> tuple[FloatArray, FloatArray]:
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    body_id = model.body(body).id
    return data.xpos[body_id].copy(), data.xquat[body_id].copy()


def _repose_root(spec: mujoco.MjSpec, palm_body: str) -> None:
    """Move the root bodies so that the palm frame coincides with the world frame."""
    if palm_body == "world":
        return
    model = spec.compile()
    pos, quat = _world_T_body(model, palm_body)
    inv_quat = np.zeros(4)
    mujoco.mju_negQuat(inv_quat, quat)
    for root in spec.worldbody.bodies:
        # palm_T_root = inv(world_T_palm) * world_T_root
        rel_pos = np.zeros(3)
        mujoco.mju_rotVecQuat(rel_pos, np.asarray(root.pos, dtype=float) - pos, inv_quat)
        rel_quat = np.zeros(4)
        mujoco.mju_mulQuat(rel_quat, inv_quat, np.asarray(root.quat, dtype=float))
        root.pos, root.quat = rel_pos, rel_quat


def build_hand_spec(name: str) -> mujoco.MjSpec:
    """Uncompiled model of hand ``name``: palm at the origin, ``tip_<finger>`` sites added.

    Returns a fresh copy each call; the parsed and re-posed original is cached.
    """
    return _prepared_hand_spec(name).copy()


@functools.cache
def _prepared_hand_spec(name: str) -> mujoco.MjSpec:
    hand = hand_spec(name)
    spec = hand.build()
    _repose_root(spec, hand.palm_body)
    raw = spec.compile()
    known = hand.tip_offsets() if hand.tip_offsets else {}
    for finger, body_name in hand.finger_bodies.items():
        body = spec.body(body_name)
        if body is None:
            raise ModelFileError(f"{name}: the model has no body {body_name!r} for the {finger}")
        if finger in hand.tip_sites:
            site = spec.site(hand.tip_sites[finger])
            pos = np.asarray(site.pos, dtype=float).copy()
        elif finger in known:
            pos = known[finger]
        else:
            pos = _geometric_tip(raw, body_name)
        body.add_site(name=f"tip_{finger}", pos=pos, size=[0.004, 0, 0], rgba=[1, 0.2, 0.2, 1], group=4)
    if hand.palm_body == "world":
        # MuJoCo filters contacts between a body and its parent, except when the parent is the
        # world; a palm fused into the world would collide with every finger's first link.
        for child in spec.worldbody.bodies:
            spec.add_exclude(bodyname1="world", bodyname2=child.name)
        # its URDF collision meshes overlap the palm at rest: those overlaps are not collisions
        model = spec.compile()
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        pairs = set()
        for contact in data.contact[: data.ncon]:
            b1, b2 = model.geom_bodyid[contact.geom1], model.geom_bodyid[contact.geom2]
            if 0 in (b1, b2):
                pairs.add((model.body(b1).name, model.body(b2).name))
        for b1, b2 in sorted(pairs):
            spec.add_exclude(bodyname1=b1, bodyname2=b2)
    return spec


@functools.cache
def load_hand(name: str) -> HandModel:
    """Compiled :class:`HandModel` of hand ``name`` (cached per process)."""
    hand = hand_spec(name)
    model = _prepared_hand_spec(name).copy().compile()
    joint_ids = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    joint_names = tuple(model.joint(j).name for j in joint_ids)
    limits = model.jnt_range[joint_ids].astype(np.float64)
    finger_joints: dict[Finger, tuple[int, ...]] = {}
    for finger, body_name in hand.finger_bodies.items():
        chain: list[int] = []
        body_id = model.body(body_name).id
        palm_id = model.body(hand.palm_body).id
        while body_id > 0 and body_id != palm_id:
            chain.extend(i for i, j in enumerate(joint_ids) if model.jnt_bodyid[j] == body_id)
            body_id = model.body_parentid[body_id]
        finger_joints[finger] = tuple(sorted(chain))
    tips = np.array([model.site(f"tip_{f}").id for f in hand.fingers], dtype=np.int64)
    return HandModel(
        spec=hand,
        model=model,
        joint_names=joint_names,
        joint_limits=limits,
        finger_joints=finger_joints,
        tip_site_ids=tips,
    )
