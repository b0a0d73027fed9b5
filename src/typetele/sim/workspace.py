"""The arms' workspace on the simulated table: where a palm target may go, per arm.

The box is the table top's footprint, from :data:`~typetele.sim.constants.PALM_TABLE_CLEARANCE`
above the top up to the arm's reach, cut to the arm's reach around its base on every
axis. It is given in each arm's base frame (the arm controller's frame); the bases are
upright, so the world box only shifts. Real rigs give their own box in their
configuration (:attr:`typetele.teleop.rig.Rig.workspace`).
"""

from __future__ import annotations

import numpy as np

from typetele.control.safety import WorkspaceBox
from typetele.robots.fingers import SIDES, Side
from typetele.sim import constants as C


def table_workspace(side: Side) -> WorkspaceBox:
    """The box, in ``side``'s arm base frame (m), that its palm targets are clamped into."""
    base = C.ARM_BASE_POS[side] + np.array([0.0, 0.0, C.ARM_MOUNT_HEIGHT])
    (cx, cy), (hx, hy, _) = C.TABLE_CENTER, C.TABLE_HALF
    world_lower = np.array([cx - hx, cy - hy, C.TABLE_Z + C.PALM_TABLE_CLEARANCE])
    world_upper = np.array([cx + hx, cy + hy, base[2] + C.ARM_REACH])
    reach = np.full(3, C.ARM_REACH)
    return WorkspaceBox(np.maximum(world_lower - base, -reach), np.minimum(world_upper - base, reach))


def table_workspaces() -> dict[str, WorkspaceBox]:
    """Side -> :func:`table_workspace` of both arms."""
    return {s: table_workspace(s) for s in SIDES}
