"""Task 6, spray water: grasp the spray bottle by its grip and pull its trigger (a sprung hinge) through its travel.

The bottle is shaped around ``trigger_grasp``'s design objects: the grip is the
type's cylinder made oval, as a sprayer's grip is (3.6 cm front to back, 4.4 cm across,
over the design's 3.2 cm so the middle-ring-thumb wrap squeezes it firmly; being oval,
it hardly turns in the wrap), its top front cut back in a recess the index's middle
phalanx crosses; the trigger plate sits where the type's second design object (the
trigger, ``travel`` 12 mm) sits relative to the grip, at the foot of a lever hinged
in the head; the lever's whole face takes the finger, as a real trigger's does. The
index rests on it early in its curl; the contract pushes it back past its 10 mm travel
(the back stop) against a light return spring. Bottle frame: z up
along the grip, x towards the nozzle; origin at the grip's design centre. A 0.6 l
sprayer, half full (0.4 kg).

The pump: each pull of the trigger through its travel (from below ``REARM`` to past
``PULLED``) sprays a burst of ``BURST`` droplets of water
(:mod:`~typetele.sim.tasks.water`) out of the nozzle at ``SPRAY_SPEED`` along the
nozzle's axis, a narrow cone; until sprayed, the droplets wait off the scene (the
bottle's water is part of its mass). The sprayed droplets fly and land under
physics. The target is a plant's tray on the table ahead of the bottle: success is
water on the target (at least ``WETTED`` droplets in the tray) with the bottle
still in the hand, off the table.
"""

from __future__ import annotations

import mujoco
import numpy as np

from typetele.control.rotations import quat_from_rotvec, quat_to_matrix
from typetele.devices.robot import Pose
from typetele.sim.constants import TABLE_Z
from typetele.sim.tasks.base import (
    HandGoal,
    Phase,
    Task,
    add_basket,
    add_free_body,
    backed_off,
    body_pos,
    body_subtree_geoms,
    design_object,
    design_pose,
    grasp_palm,
    hinge_angle,
    moved,
    set_free_pose,
    touching,
)
from typetele.sim.tasks.water import Water

TYPE = "trigger_grasp"
LEVER = 0.03  # m, hinge to the trigger plate's centre
#: rad, the trigger's travel to its back stop: 10 mm at the plate, less than the 12 mm the index's
#: contract pulls it (the type's design ``travel``), so a full curl pulls it past its travel
TRAVEL = 0.010 / LEVER
PULLED = 0.9 * TRAVEL  # a pull: the pump sprays once the trigger passes this
REARM = 0.3 * TRAVEL  # ... and sprays again only after the trigger has come back below this
WIDEN = 0.030  # m, the plate's extension towards the grip
#: N m / rad, return spring (preloaded by 0.2 rad): ~1.1 N at the plate at rest, ~2.8 N pulled; a softer
#: one lets the index, resting on the trigger, pump it as the wrap squeezes the grip
SPRING = 0.16
#: m, the grip: mean semi-axis and half length. Its section is oval, GRIP_R - GRIP_OVAL front to back (bottle x)
#: and GRIP_R + GRIP_OVAL across (y), over the type's 1.6 cm design cylinder so the wrap squeezes it firmly. The
#: index's push on the trigger, off the grip's axis, turns a round grip in the hand (the plate then slips away
#: from the finger before its travel); the wrap keys an oval one (a few degrees by the end of the pull, not ~15)
GRIP_R, GRIP_HALF, GRIP_OVAL = 0.020, 0.065, 0.002
GRIP_Z = -0.007  # m, grip centre in the bottle frame (its top 1.3 cm past the design cylinder's, for the thumb)
#: m, the grip's top, from SHOULDER_Z up, is RECESS slimmer and set RECESS back along RECESS_DIR (bottle x, y;
#: towards the thumb): its front, where the index's middle phalanx crosses towards the trigger, is cut back by
#: about 2 RECESS (a finger recess) while the thumb's side stays flush; on a plain rim the phalanx catches and the
#: index stalls short of the trigger's travel
SHOULDER_Z, RECESS, RECESS_DIR = 0.048, 0.003, np.array([-np.sqrt(0.75), 0.5])
BODY_R, BODY_HALF = 0.04, 0.06  # m, the reservoir below the grip (0.6 l)
BASE_Z = GRIP_Z - GRIP_HALF - 2 * BODY_HALF  # m, bottom of the bottle in its frame
#: bottle frame relative to the grip's design frame (design z runs towards the ring finger: bottle -z)
GRIP_T_BOTTLE = Pose([0.0, 0.0, 0.0], quat_from_rotvec([np.pi, 0.0, 0.0]))
WATER = Water("spray", 24, radius=0.004, mass=0.001)
BURST = 6  # droplets per pull
SPRAY_SPEED = 1.6  # m/s out of the nozzle
#: the burst's directions: turns (rad) about the nozzle's up and side axes, a narrow cone
CONE = ((0.0, 0.0), (0.05, 0.02), (-0.05, 0.02), (0.03, -0.04), (-0.03, -0.04), (0.0, 0.05))
PARKED = np.array([-3.5, -1.0, 0.0])  # m, where unsprayed droplets wait (on the floor, far off the scene)
TARGET = np.array([0.86, -0.20, TABLE_Z])  # m, the plant's tray on the table ahead of the bottle
TARGET_INNER = np.array([0.10, 0.12, 0.025])  # m, its inner half sizes
TARGET_WALL = 0.02  # m, a heavy saucer: the fast droplets do not pass through its floor
WETTED = 3  # droplets in the tray that make a spray
LIFT = 0.1  # m the bottle is lifted before the spray
BOX, CYL, MESH = mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_MESH


def _add_oval(spec: mujoco.MjSpec, name: str, semi: tuple[float, float], half: float, n: int = 32) -> str:
    """An elliptic prism mesh ``name``: semi-axes ``semi`` (x, y), ``half`` its half-height along z."""
    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    ring = np.stack([semi[0] * np.cos(a), semi[1] * np.sin(a)], axis=1)
    verts = np.concatenate([np.column_stack([ring, np.full(n, z)]) for z in (-half, half)])
    spec.add_mesh(name=name, uservert=verts.ravel().tolist())
    return name


def _in_bottle(palm_point: np.ndarray) -> np.ndarray:
    """A point given in the palm frame (right hand, grasped) in the bottle frame."""
    palm_T_bottle = design_pose(TYPE, "right", 0).compose(GRIP_T_BOTTLE)
    return palm_T_bottle.inverse().compose(Pose(palm_point, [1, 0, 0, 0])).pos


def spray_reach(drop: float) -> float:
    """How far (m, horizontally) a level jet at ``SPRAY_SPEED`` carries over a ``drop`` m fall, with drag."""
    tau, g = WATER.drag_s, 9.81
    t = np.sqrt(2 * drop / g)
    for _ in range(20):  # Newton on z(t) = g tau (t - tau (1 - exp(-t / tau))) = drop
        f = g * tau * (t - tau * (1 - np.exp(-t / tau))) - drop
        t -= f / (g * tau * (1 - np.exp(-t / tau)))
    return float(SPRAY_SPEED * tau * (1 - np.exp(-t / tau)))


class Spray(Task):
    name = "spray"
    title = "Spray Water"
    description = "Use the spray bottle to spray water toward the target direction."
    type_ids = {"right": (TYPE,)}  # noqa: RUF012
    time_limit = 13.0

    def build(self, spec: mujoco.MjSpec) -> None:
        bottle = add_free_body(spec, "bottle")  # a 0.6 l trigger sprayer, half full: 0.4 kg
        clear, white = [0.3, 0.6, 0.9, 0.85], [0.95, 0.95, 0.95, 1]
        bottle.add_geom(name="bottle_body", type=CYL, size=[BODY_R, BODY_HALF, 0],
                        pos=[0, 0, BASE_Z + BODY_HALF], mass=0.3, condim=4, rgba=clear)
        grip_low, grip_top = GRIP_Z - GRIP_HALF, GRIP_Z + GRIP_HALF
        # the grip (oval prisms): below the shoulder, and its slimmer top set back from the index's recess
        oval = (GRIP_R - GRIP_OVAL, GRIP_R + GRIP_OVAL)
        low = _add_oval(spec, "bottle_grip", oval, (SHOULDER_Z - grip_low) / 2)
        top = _add_oval(spec, "bottle_grip_top", (oval[0] - RECESS, oval[1] - RECESS), (grip_top - SHOULDER_Z) / 2)
        bottle.add_geom(name="bottle_grip", type=MESH, meshname=low, pos=[0, 0, (SHOULDER_Z + grip_low) / 2],
                        mass=0.045, condim=4, friction=[1.0, 0.01, 0.001], rgba=white)
        bottle.add_geom(name="bottle_grip_top", type=MESH, meshname=top,
                        pos=[*(RECESS * RECESS_DIR), (grip_top + SHOULDER_Z) / 2], mass=0.005, condim=4,
                        friction=[1.0, 0.01, 0.001], rgba=white)
        # the trigger: the type's second design object (a 6 x 10 x 20 mm plate facing the index pad, at
        # its place relative to the grip) at the foot of a lever that hangs from a hinge in the head;
        # the index pushes the plate (or the lever's face above it) back along bottle -x (palm -x) as it
        # curls to the contract
        t = self.trigger_layout()
        plate = t["plate"]
        hinge = plate + np.array([0.0, 0.0, LEVER])
        head_z = hinge[2] + 0.006
        bottle.add_geom(name="bottle_head", type=BOX, size=[0.045, (plate[1] + 0.032) / 2, 0.015],
                        pos=[0.02, (plate[1] - 0.008) / 2, head_z + 0.015], mass=0.04, rgba=white)
        # a slim neck from the grip up to the head, set back from the index's curl
        bottle.add_geom(name="bottle_neck", type=CYL, size=[0.007, (head_z - grip_top) / 2 + 0.002, 0],
                        pos=[-0.012, 0, (head_z + grip_top) / 2], mass=0.01, rgba=white)
        bottle.add_site(name="nozzle", pos=self.nozzle_local(), size=[0.004, 0, 0])
        trigger = bottle.add_body(name="trigger", pos=hinge)
        # the hinge runs along the plate's length (bottle y): the plate swings back towards the grip;
        # a preloaded spring holds it against its front stop
        trigger.add_joint(name="trigger_hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0],
                          limited=mujoco.mjtLimited.mjLIMITED_TRUE, range=[0.0, TRAVEL], stiffness=SPRING,
                          springref=-0.2, damping=0.002, solref_limit=[0.004, 1.0])
        # the plate runs WIDEN further towards the grip than the design box: the index pad meets
        # its face, not the box's corner
        half = t["half"] + np.array([0.0, WIDEN / 2, 0.0])
        side = np.array([0.0, -WIDEN / 2, 0.0])
        trigger.add_geom(name="trigger_lever", type=BOX, size=[half[0], half[1], LEVER / 2],
                         pos=side + np.array([0, 0, -LEVER / 2]), mass=0.005, rgba=[0.9, 0.3, 0.2, 1], condim=4)
        trigger.add_geom(name="trigger_plate", type=BOX, size=half, pos=side + np.array([0, 0, -LEVER]), mass=0.005,
                         rgba=[0.9, 0.3, 0.2, 1], condim=4)
        self._hinge = hinge
        WATER.build(spec)
        add_basket(spec, "target", TARGET, TARGET_INNER, wall=TARGET_WALL, rgba=(0.45, 0.3, 0.2, 1))
        plant = spec.worldbody.add_body(name="plant", pos=TARGET + np.array([0, 0, TARGET_WALL]))
        plant.add_geom(type=CYL, size=[0.012, 0.06, 0], pos=[0, 0, 0.06], rgba=[0.25, 0.55, 0.2, 1],
                       contype=0, conaffinity=0)
        plant.add_geom(type=mujoco.mjtGeom.mjGEOM_ELLIPSOID, size=[0.05, 0.05, 0.03], pos=[0, 0, 0.13],
                       rgba=[0.3, 0.65, 0.25, 1], contype=0, conaffinity=0)

    @staticmethod
    def trigger_layout() -> dict[str, np.ndarray]:
        """The trigger plate's centre and half sizes in the bottle frame (from the type's design box)."""
        box = design_object(TYPE, "right", 1)
        plate = _in_bottle(np.array(design_pose(TYPE, "right", 1).pos))
        # palm (x, y, z) sizes in the bottle frame (x, -z, y)
        half = np.array([box.size[0], box.size[2], box.size[1]])
        return {"plate": plate, "half": half}

    @classmethod
    def nozzle_local(cls) -> np.ndarray:
        """The nozzle in the bottle frame, m: at the front of the head, over the trigger."""
        plate = cls.trigger_layout()["plate"]
        return np.array([0.065, plate[1] / 2, plate[2] + LEVER + 0.026])

    def _pose(self, pos: np.ndarray) -> Pose:
        return Pose(pos, [1, 0, 0, 0])  # nozzle along +x, away from the robot

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        pos = np.array([0.50, -0.20, TABLE_Z - BASE_Z])
        pos[:2] += rng.uniform(-0.01, 0.01, 2)
        self.layout["bottle"] = pos
        set_free_pose(model, data, "bottle", pos)
        data.qpos[model.joint("trigger_hinge").qposadr[0]] = 0.0
        WATER.bind(model)
        grid = np.array([[i % 6, i // 6, 0.0] for i in range(WATER.count)]) * 0.05
        WATER.place(data, PARKED + grid + np.array([0.0, 0.0, WATER.radius]))
        self._sprayed, self._armed = 0, True
        self._right = body_subtree_geoms(model, "right/hand_")
        self._table = np.array([model.geom("table_top").id])

    def tick(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """The pump: a pull of the trigger through its travel sprays a burst out of the nozzle."""
        angle = hinge_angle(model, data, "trigger_hinge")
        if angle <= REARM:
            self._armed = True
        if not self._armed or angle < PULLED or self._sprayed + BURST > WATER.count:
            return
        self._armed = False
        rot = data.xmat[model.body("bottle").id].reshape(3, 3)
        nozzle = data.site_xpos[model.site("nozzle").id]
        for k, (yaw, pitch) in enumerate(CONE):
            direction = rot @ (quat_to_matrix(quat_from_rotvec([0.0, -pitch, yaw])) @ np.array([1.0, 0.0, 0.0]))
            i = self._sprayed + k
            start = nozzle + direction * (0.01 + 0.009 * k)
            adr, dof = model.joint(WATER.names[i]).qposadr[0], model.joint(WATER.names[i]).dofadr[0]
            data.qpos[adr : adr + 7] = [*start, 1.0, 0.0, 0.0, 0.0]
            data.qvel[dof : dof + 6] = [*(SPRAY_SPEED * direction), 0.0, 0.0, 0.0]
        self._sprayed += BURST

    def water_on_target(self, data: mujoco.MjData) -> int:
        """Droplets in the plant's tray."""
        centre = TARGET + np.array([0.0, 0.0, TARGET_WALL + TARGET_INNER[2]])
        p = WATER.positions(data)
        return int(np.count_nonzero(np.all(np.abs(p - centre) <= TARGET_INNER, axis=1)))

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        """Water sprayed onto the target (``WETTED`` droplets in the tray) while the bottle is held off the table."""
        held = (touching(model, data, "bottle", self._right) and not touching(model, data, "bottle", self._table)
                and body_pos(model, data, "bottle")[2] > self.layout["bottle"][2] + 0.03)
        return held and self.water_on_target(data) >= WETTED

    def solution(self) -> list[Phase]:
        bottle = self._pose(self.layout["bottle"])
        palm = grasp_palm(bottle.compose(GRIP_T_BOTTLE.inverse()), TYPE, "right", 0)
        up = moved(palm, [0.0, 0.0, LIFT])
        # aim: the nozzle where a level jet at SPRAY_SPEED lands in the tray's middle
        nozzle = bottle.compose(Pose(self.nozzle_local(), [1, 0, 0, 0])).pos + np.array([0.0, 0.0, LIFT])
        reach = spray_reach(nozzle[2] - (TARGET[2] + TARGET_WALL + WATER.radius))
        aim = moved(up, [TARGET[0] - reach - nozzle[0], TARGET[1] - nozzle[1], 0.0])
        grip = HandGoal(TYPE, 1.0, {"index": 0.0})
        return [
            Phase("behind the bottle", 2.0, {"right": backed_off(palm, 0.1)}, {"right": HandGoal(TYPE, 0.0)}),
            Phase("hand around the grip", 1.5, {"right": palm}),
            Phase("grip (middle, ring, thumb)", 1.0, {}, {"right": grip}),
            Phase("lift", 1.5, {"right": up}),
            Phase("aim at the plant", 1.0, {"right": aim}),
            Phase("pull the trigger (index)", 1.0, {}, {"right": HandGoal(TYPE, 1.0)}),
            Phase("hold", 0.8, {}),
        ]
