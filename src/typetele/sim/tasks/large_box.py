"""Task 8, open a large box: the left hand lifts the hinged lid, the right hand takes out the item inside."""

from __future__ import annotations

import mujoco
import numpy as np

from typetele.sim.constants import TABLE_Z
from typetele.sim.tasks.base import (
    HandGoal,
    Phase,
    Task,
    add_basket,
    add_free_body,
    body_pos,
    body_subtree_geoms,
    grasp_offset,
    hinge_angle,
    palm_down,
    set_free_pose,
    touching,
)

BOX_POS = np.array([0.55, 0.0, TABLE_Z])
INNER = np.array([0.2, 0.16, 0.11])  # m, inner half sizes: a 40 x 32 x 22 cm box
OPEN = np.radians(60)


class LargeBox(Task):
    name = "large_box"
    title = "Open a Large Box"
    description = "Open the lid of the large box with the left hand, then pick up the item inside with the right."
    type_ids = {"left": ("wide_span_grasp",), "right": ("power_sphere_grasp",)}  # noqa: RUF012
    time_limit = 16.0

    def build(self, spec: mujoco.MjSpec) -> None:
        add_basket(spec, "box", BOX_POS, INNER, wall=0.01, rgba=(0.75, 0.6, 0.4, 1))
        top = 0.01 + 2 * INNER[2]
        # the hinge is at the far edge
        lid = spec.worldbody.add_body(name="lid", pos=BOX_POS + np.array([INNER[0] + 0.01, 0, top]))
        lid.add_joint(name="lid_hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, -1, 0], range=[0, 2.0],
                      damping=0.05)
        lid.add_geom(name="lid_panel", type=mujoco.mjtGeom.mjGEOM_BOX, size=[INNER[0] + 0.01, INNER[1] + 0.01, 0.005],
                     pos=[-(INNER[0] + 0.01), 0, 0.005], mass=0.5, rgba=[0.8, 0.65, 0.45, 1])
        lid.add_geom(name="lid_tab", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.015, 0.05, 0.012],
                     pos=[-2 * (INNER[0] + 0.01) - 0.01, 0, 0.0], mass=0.02, rgba=[0.6, 0.45, 0.3, 1], condim=4)
        item = add_free_body(spec, "item")
        item.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.035, 0, 0], mass=0.1, rgba=[0.2, 0.7, 0.35, 1],
                      condim=4)

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        pos = BOX_POS + np.array([0, -0.06, 0.01 + 0.035])
        pos[:2] += rng.uniform(-0.01, 0.01, 2)
        self.layout["item"] = pos
        set_free_pose(model, data, "item", pos)
        self._right = body_subtree_geoms(model, "right/hand_")

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        top = BOX_POS[2] + 0.01 + 2 * INNER[2]
        return (hinge_angle(model, data, "lid_hinge") > OPEN and body_pos(model, data, "item")[2] > top + 0.03
                and touching(model, data, "item", self._right))

    def solution(self) -> list[Phase]:
        top = BOX_POS[2] + 0.01 + 2 * INNER[2]
        tab = np.array([BOX_POS[0] - INNER[0] - 0.03, 0.05, top])
        off_l = grasp_offset("left")
        hinge = BOX_POS[0] + INNER[0]
        item = self.layout["item"]
        return [
            Phase("left under lid tab", 2.5, {"left": palm_down(tab - off_l + np.array([-0.03, 0, 0.0]))},
                  {"left": HandGoal("wide_span_grasp", 0.3)}),
            Phase("left lift lid", 2.5, {"left": palm_down(np.array([hinge - 0.15, 0.05, top + 0.3]) - off_l)}),
            Phase("left push over", 2.0, {"left": palm_down(np.array([hinge + 0.05, 0.08, top + 0.35]) - off_l)}),
            *_pick(item, top),
        ]


def _pick(item: np.ndarray, top: float) -> list[Phase]:
    off = grasp_offset("right")
    t = "power_sphere_grasp"
    return [
        Phase("right above item", 2.0, {"right": palm_down(item - off + np.array([0, 0, 0.3]))},
              {"right": HandGoal(t, 0.0)}),
        Phase("right descend", 1.5, {"right": palm_down(item - off + np.array([0, 0, 0.06]))}),
        Phase("right grasp", 1.0, {}, {"right": HandGoal(t, 1.0)}),
        Phase("right lift out", 2.0, {"right": palm_down(np.r_[item[:2] - off[:2], top + 0.15])}),
    ]
