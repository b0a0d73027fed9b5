"""Task 5, use scissors: the left hand closes hinged scissors across a paper strip held out by the right."""

from __future__ import annotations

import mujoco
import numpy as np

from typetele.sim.constants import TABLE_Z
from typetele.sim.tasks.base import (
    HandGoal,
    Phase,
    Task,
    add_free_body,
    grasp_offset,
    hinge_angle,
    palm_down,
    set_free_pose,
)

BOX = mujoco.mjtGeom.mjGEOM_BOX
OPEN_ANGLE = 0.5  # rad, the blades' rest opening (a spring holds them open)
CLOSED_ANGLE = 0.06  # rad, below this the blades have met
BLADE_LEN = 0.08  # m


class Scissors(Task):
    name = "scissors"
    title = "Use Scissors"
    description = "Hold a paper strip with the right hand and cut it with scissors held by the left hand."
    type_ids = {"left": ("scissors_grasp",), "right": ("finger_clamp",)}  # noqa: RUF012
    time_limit = 12.0

    def build(self, spec: mujoco.MjSpec) -> None:
        sc = add_free_body(spec, "scissors")  # the lower blade and its handle ring (thumb side)
        steel, grip = [0.75, 0.76, 0.8, 1], [0.1, 0.3, 0.75, 1]
        sc.add_geom(name="lower_blade", type=BOX, size=[BLADE_LEN / 2, 0.006, 0.0015], pos=[BLADE_LEN / 2, 0, 0],
                    mass=0.03, rgba=steel)
        sc.add_geom(type=BOX, size=[0.04, 0.012, 0.004], pos=[-0.04, 0, 0], mass=0.02, rgba=grip, condim=4)
        upper = sc.add_body(name="upper_blade", pos=[0, 0, 0.004])
        upper.add_joint(name="scissors_hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1],
                        range=[0.0, OPEN_ANGLE + 0.1], stiffness=0.05, springref=OPEN_ANGLE, damping=0.002)
        upper.add_geom(type=BOX, size=[BLADE_LEN / 2, 0.006, 0.0015], pos=[BLADE_LEN / 2, 0, 0], mass=0.03,
                       rgba=steel, contype=0, conaffinity=0)
        upper.add_geom(name="upper_handle", type=BOX, size=[0.04, 0.012, 0.004], pos=[-0.04, 0, 0.002],
                       mass=0.02, rgba=grip, condim=4)
        paper = spec.worldbody.add_body(name="paper", pos=[0.5, 0.0, TABLE_Z + 0.2])
        paper.add_geom(type=BOX, size=[0.01, 0.06, 0.0004], rgba=[0.97, 0.97, 0.95, 1], contype=0, conaffinity=0)

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        pos = np.array([0.46, 0.22, TABLE_Z + 0.006])
        pos[:2] += rng.uniform(-0.01, 0.01, 2)
        self.layout["scissors"] = pos
        set_free_pose(model, data, "scissors", pos, [0.7071, 0, 0, -0.7071])  # blades towards -y
        data.qpos[model.joint("scissors_hinge").qposadr[0]] = OPEN_ANGLE

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        if hinge_angle(model, data, "scissors_hinge") > CLOSED_ANGLE:
            return False
        # the strip must lie across the blades: between pivot and tip, near the blade plane
        sid = model.body("scissors").id
        pivot, rot = data.xpos[sid], data.xmat[sid].reshape(3, 3)
        local = rot.T @ (data.xpos[model.body("paper").id] - pivot)
        return bool(0.01 < local[0] < BLADE_LEN and abs(local[2]) < 0.03)

    def solution(self) -> list[Phase]:
        sc = self.layout["scissors"]
        off = grasp_offset("left")
        return [
            Phase("above scissors", 2.0, {"left": palm_down(sc - off + np.array([0, 0, 0.12]))},
                  {"left": HandGoal("scissors_grasp", 0.0)}),
            Phase("descend", 1.2, {"left": palm_down(sc - off + np.array([0, 0, 0.07]))}),
            Phase("cut", 1.5, {}, {"left": HandGoal("scissors_grasp", 1.0)}),
        ]
