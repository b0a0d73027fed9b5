"""Compose the bimanual scene with MjSpec and hold the compiled model and its devices."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from typetele.devices.robot import Pose
from typetele.robots.arm import FLANGE_SITE, build_arm_spec
from typetele.robots.fingers import SIDES, Side
from typetele.robots.hands import build_hand_spec
from typetele.sim import constants as C
from typetele.sim.hand_physics import servo_every_joint, tune_hand

CAMERA_NAME = "l515"
WRIST_SITE = "wrist"  # site at each palm frame; the arm's tool frame


def prefix(side: Side) -> str:
    """Name prefix of everything that belongs to the ``side`` arm and hand."""
    return f"{side}/"


def _look_at_xyaxes(pos: np.ndarray, target: np.ndarray) -> list[float]:
    """MuJoCo camera ``xyaxes`` for a camera at ``pos`` looking at ``target`` (world z up)."""
    forward = target - pos
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    return [*right, *up]


def _add_environment(spec: mujoco.MjSpec) -> None:
    """Floor, table, lights, sky."""
    spec.visual.global_.offwidth = max(C.CAMERA_WIDTH, 1280)
    spec.visual.global_.offheight = max(C.CAMERA_HEIGHT, 960)
    spec.visual.headlight.ambient = [0.25, 0.25, 0.25]
    spec.visual.headlight.diffuse = [0.35, 0.35, 0.35]
    spec.visual.quality.shadowsize = 2048
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                     rgb1=[0.75, 0.8, 0.86], rgb2=[0.35, 0.38, 0.42], width=512, height=512)
    spec.add_texture(name="floor", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=[0.42, 0.43, 0.45], rgb2=[0.36, 0.37, 0.39], width=512, height=512)
    spec.add_texture(name="wood", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_FLAT,
                     rgb1=[0.70, 0.58, 0.44], rgb2=[0.66, 0.54, 0.4], mark=mujoco.mjtMark.mjMARK_RANDOM,
                     random=0.02, width=256, height=256)
    floor_mat = spec.add_material(name="floor", texrepeat=[6, 6], reflectance=0.05)
    floor_mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "floor"
    wood = spec.add_material(name="table_top", texrepeat=[3, 3], reflectance=0.08)
    wood.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "wood"
    spec.add_material(name="metal", rgba=[0.22, 0.23, 0.25, 1.0], specular=0.6, shininess=0.6)

    world = spec.worldbody
    world.add_light(name="key", pos=[0.8, 0.6, 2.6], dir=[-0.2, -0.2, -1.0], diffuse=[0.55, 0.55, 0.55],
                    specular=[0.2, 0.2, 0.2], castshadow=True)
    world.add_light(name="fill", pos=[1.6, -1.2, 2.2], dir=[-0.6, 0.5, -0.6], diffuse=[0.3, 0.3, 0.32],
                    castshadow=False)
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[4, 4, 0.05], material="floor")
    cx, cy = C.TABLE_CENTER
    hx, hy, hz = C.TABLE_HALF
    table = world.add_body(name="table", pos=[cx, cy, C.TABLE_Z - hz])
    table.add_geom(name="table_top", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, hz], material="table_top",
                   friction=[0.8, 0.005, 0.0001])
    leg_h = (C.TABLE_Z - 2 * hz) / 2
    for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)]):
        table.add_geom(name=f"table_leg{i}", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.03, 0.03, leg_h],
                       pos=[sx * (hx - 0.06), sy * (hy - 0.06), -hz - leg_h], material="metal",
                       contype=0, conaffinity=0)


def _match_options(spec: mujoco.MjSpec) -> None:
    """Give a child spec the scene's solver options (the scene's always win on attach)."""
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = C.IMPRATIO
    spec.option.timestep = C.TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST


def _palm_alignment(name: str) -> tuple[np.ndarray, np.ndarray]:
    """Pose (pos, wxyz) of hand ``name``'s palm frame in the LEAP palm frame of its side.

    Chosen so that both hands' knuckle frames coincide (see :mod:`typetele.library.transfer`):
    the other hand's fingers occupy the LEAP's place on the flange, and the wrist site stays
    where the LEAP's palm frame is.
    """
    from typetele.library.transfer import knuckle_frame
    from typetele.robots.hands import hand_spec, load_hand

    side = hand_spec(name).side
    leap, other = knuckle_frame(load_hand(f"leap_{side}")), knuckle_frame(load_hand(name))
    rotation = leap.rotation @ other.rotation.T
    pos = leap.origin - rotation @ other.origin
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rotation.reshape(9))
    return pos, quat


def _hand_spec(side: Side, family: str = "leap") -> mujoco.MjSpec:
    """The ``family`` hand for ``side`` with the sim's gains, friction, gravity compensation and wrist site."""
    from typetele.robots.hands import hand_spec

    name = f"{family}_{side}"
    spec_info = hand_spec(name)
    hand = build_hand_spec(name)
    if family != "leap":
        servo_every_joint(hand, name)
    tune_hand(hand)
    _match_options(hand)
    if family != "leap":
        return _mount_other_hand(hand, spec_info.palm_body, name, side)
    palm = hand.body("palm")
    palm.add_site(name=WRIST_SITE, size=[0.006, 0, 0], rgba=[0.1, 0.6, 1.0, 1.0], group=4)
    palm.pos = C.HAND_MOUNT_POS[side]
    palm.quat = C.HAND_MOUNT_QUAT
    # adapter plate between flange and palm (visual)
    palm.add_geom(name="adapter", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.036, 0.006],
                  pos=[-0.045, -0.035 if side == "right" else 0.035, 0.018], rgba=[0.15, 0.15, 0.16, 1],
                  contype=0, conaffinity=0, density=0)
    return hand


def _mount_other_hand(hand: mujoco.MjSpec, palm_body: str, name: str, side: Side) -> mujoco.MjSpec:
    """Place a non-LEAP hand on the flange where the LEAP's knuckles would be; wrist site at the LEAP palm frame."""
    if palm_body == "world" or len(hand.worldbody.bodies) != 1:
        from typetele.errors import ModelFileError

        raise ModelFileError(f"{name}: the simulator needs a hand with one root body (its palm or forearm)")
    align_pos, align_quat = _palm_alignment(name)  # leap_palm_T_palm
    mount_pos, mount_quat = C.HAND_MOUNT_POS[side], C.HAND_MOUNT_QUAT  # flange_T_leap_palm
    flange_pos, flange_quat = np.zeros(3), np.zeros(4)
    mujoco.mju_mulPose(flange_pos, flange_quat, mount_pos, mount_quat, align_pos, align_quat)
    root = hand.worldbody.first_body()
    root_pos, root_quat = np.zeros(3), np.zeros(4)  # flange_T_root = flange_T_palm * palm_T_root
    mujoco.mju_mulPose(root_pos, root_quat, flange_pos, flange_quat, np.asarray(root.pos, dtype=float),
                       np.asarray(root.quat, dtype=float))
    root.pos, root.quat = root_pos, root_quat
    wrist_pos, wrist_quat = np.zeros(3), np.zeros(4)  # palm_T_leap_palm
    mujoco.mju_negPose(wrist_pos, wrist_quat, align_pos, align_quat)
    hand.body(palm_body).add_site(name=WRIST_SITE, pos=wrist_pos, quat=wrist_quat, size=[0.006, 0, 0],
                                  rgba=[0.1, 0.6, 1.0, 1.0], group=4)
    return hand


def _arm_spec() -> mujoco.MjSpec:
    """The Gen3 with gravity compensation and its links out of collision (they are kept clear of objects)."""
    arm = build_arm_spec()
    for body in arm.bodies[1:]:
        body.gravcomp = 1.0
    for geom in arm.geoms:
        geom.contype = 0
        geom.conaffinity = 0
    _match_options(arm)
    return arm


def build_scene_spec(*, extras: Callable[[mujoco.MjSpec], None] | None = None, hand: str = "leap") -> mujoco.MjSpec:
    """The full bimanual scene, uncompiled.

    Args:
        extras: adds task objects to the spec (called last, with the world body free to extend).
        hand: hand family on both arms (``leap``, ``allegro``, ``shadow``).
    """
    spec = mujoco.MjSpec()
    spec.modelname = "typetele_bimanual"
    spec.option.timestep = C.TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = C.IMPRATIO
    spec.compiler.degree = False
    _add_environment(spec)
    for side in SIDES:
        pedestal = spec.worldbody.add_body(name=f"{side}_pedestal", pos=C.ARM_BASE_POS[side])
        pedestal.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.09, 0.09, 0.006], pos=[0, 0, 0.006],
                          material="metal", contype=0, conaffinity=0)
        frame = spec.worldbody.add_frame(pos=C.ARM_BASE_POS[side] + np.array([0, 0, C.ARM_MOUNT_HEIGHT]))
        arm = _arm_spec()
        arm.site(FLANGE_SITE).attach_body(_hand_spec(side, hand).worldbody.first_body(), "hand_", "")
        spec.attach(arm, prefix=prefix(side), frame=frame)
    cam_quat = np.zeros(4)
    xy = np.array(_look_at_xyaxes(C.CAMERA_POS, C.CAMERA_LOOKAT)).reshape(2, 3)
    rot = np.stack([xy[0], xy[1], np.cross(xy[0], xy[1])], axis=1)
    mujoco.mju_mat2Quat(cam_quat, rot.reshape(9))
    fovy = float(np.degrees(2 * np.arctan(C.CAMERA_HEIGHT / 2 / C.CAMERA_FY)))
    spec.worldbody.add_camera(name=CAMERA_NAME, pos=C.CAMERA_POS, quat=cam_quat, fovy=fovy)
    # the camera body (a box the size of an L515 puck) on a stand
    cam_body = spec.worldbody.add_body(name="l515_body", pos=C.CAMERA_POS, quat=cam_quat)
    cam_body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.031, 0.013], pos=[0, 0, 0.02],
                      rgba=[0.1, 0.1, 0.1, 1], contype=0, conaffinity=0, group=2)
    if extras is not None:
        extras(spec)
    return spec


@dataclass
class World:
    """A compiled scene: model, data, and the simulated devices bound to it.

    ``step()`` advances physics by one ``TIMESTEP`` and runs each arm's servo every
    ``ARM_SERVO_DECIMATION`` steps. Devices read from and write to ``data`` only here.
    ``tick`` (a task's mechanisms: a sprayer's pump, paper that the blades cut) is called
    with ``(model, data)`` after every servo period.
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    arms: dict[Side, object] = field(default_factory=dict)
    hands: dict[Side, object] = field(default_factory=dict)
    tick: Callable[[mujoco.MjModel, mujoco.MjData], None] | None = None
    _steps: int = 0

    @classmethod
    def create(cls, *, extras: Callable[[mujoco.MjSpec], None] | None = None,
               tick: Callable[[mujoco.MjModel, mujoco.MjData], None] | None = None, hand: str = "leap") -> World:
        """Compile the scene with ``hand`` (a hand family) on both arms and bind its devices."""
        from typetele.sim.arm import SimArm
        from typetele.sim.hand import SimHand

        model = build_scene_spec(extras=extras, hand=hand).compile()
        data = mujoco.MjData(model)
        world = cls(model=model, data=data, tick=tick)
        for side in SIDES:
            world.arms[side] = SimArm(model, data, side)
            world.hands[side] = SimHand(model, data, side, hand=f"{hand}_{side}")
        world.reset()
        return world

    @property
    def time(self) -> float:
        return float(self.data.time)

    def reset(self, *, settle: Callable[[mujoco.MjModel, mujoco.MjData], None] | None = None) -> None:
        """Arms at home, hands open, ``settle`` (a task's object placement) applied, then kinematics."""
        mujoco.mj_resetData(self.model, self.data)
        for side, arm in self.arms.items():
            arm.place(Pose(C.PALM_START_POS[side], [1, 0, 0, 0]), frame="world")  # type: ignore[attr-defined]
        for hand in self.hands.values():
            hand.reset()  # type: ignore[attr-defined]
        if settle is not None:
            settle(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)
        for arm in self.arms.values():
            arm.sync()  # type: ignore[attr-defined]
        for hand in self.hands.values():
            hand.sync()  # type: ignore[attr-defined]
        self._steps = 0

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps."""
        for _ in range(n):
            if self._steps % C.ARM_SERVO_DECIMATION == 0:
                dt = C.TIMESTEP * C.ARM_SERVO_DECIMATION
                for arm in self.arms.values():
                    arm.servo(dt)  # type: ignore[attr-defined]
                for hand in self.hands.values():
                    hand.apply()  # type: ignore[attr-defined]
            mujoco.mj_step(self.model, self.data)
            self._steps += 1
            if self._steps % C.ARM_SERVO_DECIMATION == 0:
                for arm in self.arms.values():
                    arm.sync()  # type: ignore[attr-defined]
                for hand in self.hands.values():
                    hand.sync()  # type: ignore[attr-defined]
                if self.tick is not None:
                    self.tick(self.model, self.data)
