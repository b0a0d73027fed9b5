"""Dynamic scenes for the physics tests of types: hands under PD control around free test objects.

A scene holds one or two hands, each with its palm at a given pose in the scene frame (the
palm frame of the hand itself for a single hand, the pair frame of a bimanual type), welded
in place or carried by three slide joints (a wrist that a test can move). The hands get the
simulator's PD gains, torque limit and pad friction (:func:`typetele.sim.hand_physics.tune_hand`),
so a posture that holds here holds in the bimanual simulation. Test objects are free rigid
bodies made of :class:`~typetele.library.schema.Part` solids; fixtures (a table, a drawer, a
button) are added by the tests through ``extras``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np
import numpy.typing as npt

from typetele.library.posture_scene import object_for_hand
from typetele.library.schema import HoldBody, Part
from typetele.library.shapes import shape_geoms, shape_volume
from typetele.robots.hands import HandModel, build_hand_spec, load_hand
from typetele.sim import constants as C
from typetele.sim.hand_physics import servo_every_joint, tune_hand

FloatArray = npt.NDArray[np.float64]
IDENTITY_QUAT = (1.0, 0.0, 0.0, 0.0)
OBJECT_FRICTION = (1.0, 0.005, 0.0001)  # sliding, torsional, rolling
#: body that carries the palm of a hand whose model fuses its palm into the world
FUSED_PALM = "fused_palm"
WRIST_KP = 4000.0  # N/m of the slide joints carrying a movable hand
WRIST_KV = 150.0  # N s/m
WRIST_FORCE = 200.0  # N
PALM = "palm"  # contact label of hand bodies outside the fingers


@dataclass(frozen=True)
class HandPlacement:
    """Where a hand sits in a scene.

    Attributes:
        hand: hand model name (``leap_right``).
        pos, quat: its palm frame in the scene frame (m, wxyz).
        movable: carried by three slide joints along the scene axes (a driven wrist).
    """

    hand: str
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = IDENTITY_QUAT
    movable: bool = False


@dataclass
class PlacedHand:
    """A hand inside a compiled scene: its joint and actuator addresses and body labels."""

    placement: HandPlacement
    model: HandModel
    prefix: str
    qpos: npt.NDArray[np.int64]  # (n_joints,) qpos addresses, hand joint order
    dofs: npt.NDArray[np.int64]
    actuators: npt.NDArray[np.int64]  # (k,) actuator ids of the servoed joints
    actuated: npt.NDArray[np.int64]  # (k,) their indices in the hand's joint order (a mimic joint has none)
    labels: dict[int, str]  # body id -> finger name or PALM
    palm_body: int
    wrist_qpos: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    wrist_actuators: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


@dataclass
class PhysicsScene:
    """A compiled scene: model, data, its hands and its free bodies (name -> body id)."""

    model: mujoco.MjModel
    data: mujoco.MjData
    hands: list[PlacedHand]
    bodies: dict[str, int]
    supports: dict[str, int] = field(default_factory=dict)  # body name -> its weld to the world

    def support(self, on: bool) -> None:
        """Hold every free body in place (as its table or hook would), or let it go."""
        for eq in self.supports.values():
            self.data.eq_active[eq] = on

    # ------------------------------------------------------------ state
    def reset(self, postures: Sequence[FloatArray]) -> None:
        """Initial state with hand ``i`` at ``postures[i]`` (rad, hand joint order), targets there too."""
        mujoco.mj_resetData(self.model, self.data)
        self.support(False)
        for hand, q in zip(self.hands, postures, strict=True):
            self.data.qpos[hand.qpos] = q
            self.data.ctrl[hand.actuators] = np.asarray(q)[hand.actuated]
        self.model.opt.gravity[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def command(self, index: int, q: FloatArray) -> None:
        """PD targets of hand ``index``, rad in its joint order (clipped to its limits)."""
        hand = self.hands[index]
        self.data.ctrl[hand.actuators] = hand.model.clip(np.asarray(q, dtype=float))[hand.actuated]

    def command_wrist(self, index: int, offset: FloatArray) -> None:
        """Target of a movable hand's wrist: offset (3,) m from its placement, scene axes."""
        self.data.ctrl[self.hands[index].wrist_actuators] = offset

    def set_gravity(self, vector: FloatArray) -> None:
        self.model.opt.gravity[:] = vector

    def step(self, seconds: float) -> None:
        mujoco.mj_step(self.model, self.data, nstep=max(1, round(seconds / self.model.opt.timestep)))

    def ramp(self, starts: Sequence[FloatArray], ends: Sequence[FloatArray], seconds: float) -> None:
        """Move every hand's targets from ``starts`` to ``ends`` over ``seconds`` (smooth-step)."""
        steps = max(1, round(seconds / self.model.opt.timestep))
        for k in range(1, steps + 1):
            s = k / steps
            s = s * s * (3.0 - 2.0 * s)
            for i, (a, b) in enumerate(zip(starts, ends, strict=True)):
                self.command(i, a + s * (b - a))
            mujoco.mj_step(self.model, self.data)

    def body_position(self, name: str) -> FloatArray:
        """(3,) m centre of mass of free body ``name`` in the scene frame."""
        return self.data.xipos[self.bodies[name]].copy()

    # ------------------------------------------------------------ contacts
    def touching(self, geoms_or_body: set[int] | int) -> set[tuple[int, str]]:
        """(hand index, finger or ``palm``) pairs in contact with a body id or a set of geom ids."""
        found: set[tuple[int, str]] = set()
        model = self.model
        for c in self.data.contact[: self.data.ncon]:
            if c.dist > 1e-4:
                continue
            for mine, other in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                if isinstance(geoms_or_body, int):
                    hit = model.geom_bodyid[mine] == geoms_or_body
                else:
                    hit = mine in geoms_or_body
                if not hit:
                    continue
                body = int(model.geom_bodyid[other])
                for i, hand in enumerate(self.hands):
                    if body in hand.labels:
                        found.add((i, hand.labels[body]))
        return found

    def hand_force_on(self, body: int) -> dict[tuple[int, str], float]:
        """Normal contact force (N) each (hand, finger or palm) puts on ``body``."""
        forces: dict[tuple[int, str], float] = {}
        wrench = np.zeros(6)
        for k, c in enumerate(self.data.contact[: self.data.ncon]):
            b1, b2 = int(self.model.geom_bodyid[c.geom1]), int(self.model.geom_bodyid[c.geom2])
            if body not in (b1, b2):
                continue
            other = b2 if b1 == body else b1
            for i, hand in enumerate(self.hands):
                if other in hand.labels:
                    mujoco.mj_contactForce(self.model, self.data, k, wrench)
                    key = (i, hand.labels[other])
                    forces[key] = forces.get(key, 0.0) + abs(float(wrench[0]))
        return forces

    def snapshot(self) -> FloatArray:
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.zeros(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, state, spec)
        return state

    def restore(self, state: FloatArray) -> None:
        mujoco.mj_setState(self.model, self.data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(self.model, self.data)


# --------------------------------------------------------------------------- building


def part_in_hand(part: Part, hand: HandModel) -> Part:
    """A part stored in the right LEAP palm frame, for ``hand`` (mirrored for a left hand, mapped
    onto another hand's palm frame as its design objects are)."""
    return object_for_hand(part, hand)  # type: ignore[arg-type,return-value]


def _rotate(vector: Sequence[float], quat: Sequence[float]) -> FloatArray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(vector, dtype=float), np.asarray(quat, dtype=float))
    return out


def transformed(part: Part, pos: Sequence[float], quat: Sequence[float]) -> Part:
    """``part`` carried by the rigid transform (pos, quat): palm frame -> scene frame."""
    out_quat = np.zeros(4)
    mujoco.mju_mulQuat(out_quat, np.asarray(quat, dtype=float), np.asarray(part.quat, dtype=float))
    return dataclasses.replace(
        part,
        pos=tuple(float(v) for v in _rotate(part.pos, quat) + np.asarray(pos)),  # type: ignore[arg-type]
        quat=tuple(float(v) for v in out_quat),  # type: ignore[arg-type]
    )


def body_in_hand(body: HoldBody, hand: HandModel) -> HoldBody:
    """A hold body stored in the right palm frame, in ``hand``'s palm frame (mirrored for a left
    hand: positions reflected across the x-z plane, a hinge axis as the pseudo-vector it is; on
    another hand than LEAP carried by :func:`typetele.library.transfer.palm_map`, then moved out of
    the palm as one rigid body until the open hand clears it as LEAP's did,
    :func:`typetele.library.open_clearance.clearance_shift`)."""
    from typetele.library.posture_scene import objects_for_hand
    from typetele.library.transfer import palm_map

    mapping = palm_map(hand.name)
    if hand.spec.side != "left" and mapping is None:
        return body
    parts, shift = objects_for_hand(body.parts, hand)  # type: ignore[arg-type]
    hinge = body.hinge
    if hinge is not None:
        pos, axis = np.asarray(hinge.pos, dtype=float), np.asarray(hinge.axis, dtype=float)
        if hand.spec.side == "left":
            pos, axis = pos * (1.0, -1.0, 1.0), axis * (-1.0, 1.0, -1.0)
        if mapping is not None:
            pos, axis = mapping.point(pos) + shift, mapping.rotation @ axis
        hinge = dataclasses.replace(hinge, pos=tuple(float(v) for v in pos), axis=tuple(float(v) for v in axis))
    return dataclasses.replace(body, parts=tuple(parts), hinge=hinge)  # type: ignore[arg-type]


def body_transformed(body: HoldBody, pos: Sequence[float], quat: Sequence[float]) -> HoldBody:
    """A hold body carried by the rigid transform (pos, quat)."""
    hinge = body.hinge
    if hinge is not None:
        hinge = dataclasses.replace(
            hinge,
            pos=tuple(float(v) for v in _rotate(hinge.pos, quat) + np.asarray(pos)),  # type: ignore[arg-type]
            axis=tuple(float(v) for v in _rotate(hinge.axis, quat)),  # type: ignore[arg-type]
        )
    return dataclasses.replace(body, parts=tuple(transformed(p, pos, quat) for p in body.parts), hinge=hinge)


def add_solid(
    body: mujoco.MjsBody, part: Part, *, mass: float, rgba: Sequence[float], name: str = "", **geom: object
) -> list[mujoco.MjsGeom]:
    """Add the geoms of ``part`` (pose in ``body``'s frame) to ``body``, ``mass`` kg spread over them."""
    geoms = shape_geoms(part.shape, part.size, part.pos, part.quat)
    added = []
    for j, g in enumerate(geoms):
        added.append(
            body.add_geom(
                name=f"{name}_{j}" if name else "",
                type=mujoco.mjtGeom(g.type),
                size=list(g.size),
                pos=list(g.pos),
                quat=list(g.quat),
                mass=mass / len(geoms),
                rgba=list(rgba),
                **geom,
            )
        )
    return added


def add_test_body(spec: mujoco.MjSpec, body: HoldBody, name: str, parent: mujoco.MjsBody | None = None) -> None:
    """A rigid body of ``body.parts`` (poses in the scene frame) weighing ``body.mass`` kg: free,
    or hinged to ``parent`` when ``body.hinge`` is set (its axis and point in the scene frame)."""
    volumes = np.array([max(shape_volume(p.shape, p.size), 1e-12) for p in body.parts])
    owner = (parent if parent is not None else spec.worldbody).add_body(name=name)
    if body.hinge is None:
        owner.add_freejoint(name=f"{name}_free")
    else:
        owner.add_joint(
            name=f"{name}_hinge",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            pos=list(body.hinge.pos),
            axis=list(body.hinge.axis),
            range=list(body.hinge.range),
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            damping=0.002,
        )
    for k, (part, volume) in enumerate(zip(body.parts, volumes, strict=True)):
        add_solid(
            owner,
            part,
            mass=body.mass * volume / volumes.sum(),
            rgba=(0.95, 0.62, 0.2, 1.0),
            name=f"{name}_part{k}",
            friction=list(OBJECT_FRICTION),
            condim=4,
        )


def _place_hand(spec: mujoco.MjSpec, index: int, placement: HandPlacement) -> str:
    hand = load_hand(placement.hand)
    child = build_hand_spec(placement.hand)
    if hand.spec.family != "leap":  # servoed as in the bimanual world: one servo a joint, mimic joints follow
        servo_every_joint(child, placement.hand)
    tune_hand(child)
    child.option.impratio = spec.option.impratio  # the scene's options win on attach; say so quietly
    child.option.cone = spec.option.cone
    child.option.timestep = spec.option.timestep
    child.option.integrator = spec.option.integrator
    prefix = f"h{index}/"
    if placement.movable:
        wrist = spec.worldbody.add_body(name=f"{prefix}wrist", pos=list(placement.pos), gravcomp=1.0)
        for axis, name in zip(np.eye(3), "xyz", strict=True):
            wrist.add_joint(
                name=f"{prefix}wrist_{name}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(axis), armature=0.05
            )
            spec.add_actuator(
                name=f"{prefix}wrist_{name}_act",
                target=f"{prefix}wrist_{name}",
                trntype=mujoco.mjtTrn.mjTRN_JOINT,
                gaintype=mujoco.mjtGain.mjGAIN_FIXED,
                biastype=mujoco.mjtBias.mjBIAS_AFFINE,
                gainprm=[WRIST_KP] + [0.0] * 9,
                biasprm=[0.0, -WRIST_KP, -WRIST_KV] + [0.0] * 7,
                forcerange=[-WRIST_FORCE, WRIST_FORCE],
                forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE,
            )
        wrist.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.005, 0, 0], mass=0.2, contype=0, conaffinity=0)
        frame = wrist.add_frame(quat=list(placement.quat))
    else:
        frame = spec.worldbody.add_frame(pos=list(placement.pos), quat=list(placement.quat))
    if hand.spec.palm_body == "world":
        # a palm fused into its model's world (Inspire): the palm's geoms and every finger root go
        # onto one body of their own, so that the hand moves and is labelled as one
        root = frame.add_body(name=f"{prefix}{FUSED_PALM}")
        excluded = [(e.bodyname1, e.bodyname2) for e in child.excludes]
        spec.attach(child, prefix=prefix, frame=root.add_frame())
        for first, second in excluded:  # what the model keeps from colliding with its world, the palm
            if "world" in (first, second):
                other = second if first == "world" else first
                spec.add_exclude(bodyname1=f"{prefix}{FUSED_PALM}", bodyname2=f"{prefix}{other}")
    else:
        frame.attach_body(child.worldbody.first_body(), prefix, "")
    return prefix


def _resolve_hand(model: mujoco.MjModel, placement: HandPlacement, prefix: str) -> PlacedHand:
    hand = load_hand(placement.hand)
    joints = [model.joint(prefix + name).id for name in hand.joint_names]
    by_joint = {
        int(model.actuator_trnid[a, 0]): a
        for a in range(model.nu)
        if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
    }
    labels: dict[int, str] = {}
    for b in range(model.nbody):
        if model.body(b).name.startswith(prefix) and not model.body(b).name.endswith("wrist"):
            labels[b] = PALM
    for finger, idx in hand.finger_joints.items():
        for j in idx:
            body = hand.model.body(int(hand.model.jnt_bodyid[hand.model.joint(hand.joint_names[j]).id])).name
            labels[model.body(prefix + body).id] = finger
    # bodies below a finger's last joint (tip bodies) belong to that finger too
    for b in range(model.nbody):
        parent = int(model.body_parentid[b])
        if b in labels and labels[b] == PALM and parent in labels and labels[parent] != PALM:
            labels[b] = labels[parent]
    placed = PlacedHand(
        placement=placement,
        model=hand,
        prefix=prefix,
        qpos=np.array([model.jnt_qposadr[j] for j in joints]),
        dofs=np.array([model.jnt_dofadr[j] for j in joints]),
        actuators=np.array([by_joint[j] for j in joints if j in by_joint], dtype=np.int64),
        actuated=np.array([i for i, j in enumerate(joints) if j in by_joint], dtype=np.int64),
        labels=labels,
        palm_body=model.body(prefix + (FUSED_PALM if hand.spec.palm_body == "world" else hand.model.body(1).name)).id,
    )
    if placement.movable:
        wj = [model.joint(f"{prefix}wrist_{a}").id for a in "xyz"]
        placed.wrist_qpos = np.array([model.jnt_qposadr[j] for j in wj])
        placed.wrist_actuators = np.array([model.actuator(f"{prefix}wrist_{a}_act").id for a in "xyz"])
    return placed


def safe_name(text: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in text)


def build_physics_scene(
    placements: Sequence[HandPlacement],
    bodies: Sequence[HoldBody] = (),
    *,
    extras: Callable[[mujoco.MjSpec], None] | None = None,
    timestep: float = C.TIMESTEP,
) -> PhysicsScene:
    """Compile a scene of hands, test bodies (parts and hinges in the scene frame) and fixtures.

    Bodies are named after ``HoldBody.name`` (made safe); a free body gets a weld to the world
    (:meth:`PhysicsScene.support`) that is off unless a test turns it on. Test bodies collide with
    the hands and fixtures, not with each other (scissors' blades pass through the wire they cut).
    """
    spec = mujoco.MjSpec()
    spec.modelname = "typetele_type_test"
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = C.IMPRATIO
    spec.option.gravity = [0.0, 0.0, 0.0]
    prefixes = [_place_hand(spec, i, p) for i, p in enumerate(placements)]
    names: dict[str, str] = {}
    for body in bodies:
        name = safe_name(body.name)
        while name in names.values():
            name += "_"
        names[body.name] = name
        parent = spec.body(names[body.hinge.to]) if body.hinge is not None else None
        add_test_body(spec, body, name, parent)
        if body.hinge is None:
            weld = spec.add_equality(
                name=f"{name}_support", type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY, name1=name
            )
            # anchor 0, relative pose identity (the body frame is the scene frame at the start), torquescale 1
            weld.data = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
    test_bodies = list(names.values())
    for i, first in enumerate(test_bodies):
        for second in test_bodies[i + 1 :]:
            spec.add_exclude(bodyname1=first, bodyname2=second)  # test bodies meet the hands, not each other
    if extras is not None:
        extras(spec)
    model = spec.compile()
    data = mujoco.MjData(model)
    hands = [_resolve_hand(model, p, prefix) for p, prefix in zip(placements, prefixes, strict=True)]
    return PhysicsScene(
        model=model,
        data=data,
        hands=hands,
        bodies={name: model.body(name).id for name in names.values()},
        supports={names[b.name]: model.equality(f"{names[b.name]}_support").id for b in bodies if b.hinge is None},
    )
