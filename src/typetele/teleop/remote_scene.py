"""A remote robot posed for the operator's console, from the state its station streams.

A robot station (``typetele robot-station``) streams each arm's palm pose in its base
frame and each hand's joint angles, not the arms' joint angles. :class:`RemoteScene`
keeps a local copy of the simulated robot (the bare scene: table, arms, hands; no task
objects) and poses it from that stream: each arm by the simulated arm's own IK
(damped least squares warm-started from the last solution, pulled towards home in its
null space, as the simulated arm servos itself), each hand at its streamed joint
angles. Palms and fingers are where the robot says; an arm's elbow is the IK's choice,
which on the simulated robot is the arm's own.

It offers what the console reads of a :class:`~typetele.teleop.live_sim.LiveSim`:
``model`` and :meth:`body_poses`.
"""

from __future__ import annotations

import threading
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt

from typetele.core.pose import Pose
from typetele.errors import TypeteleError

FloatArray = npt.NDArray[np.float64]
RESOLVE_POS_M = 1e-4  # a palm that moved less than this (and turned less than RESOLVE_ROT) keeps its arm's solution
RESOLVE_ROT = 1e-3  # rad
TRACK_ITERATIONS = 3  # IK iterations per new palm pose (from the last solution)


def hand_family_of(joint_names: dict[str, tuple[str, ...]]) -> str:
    """The simulated hand family whose models have these joints, side -> joint names.

    Raises:
        TypeteleError: no family of the simulator has them.
    """
    from typetele.robots.hands import load_hand
    from typetele.teleop.demo import sim_hand_families

    families = sim_hand_families()
    for family in families:
        if all(load_hand(f"{family}_{side}").joint_names == tuple(names) for side, names in joint_names.items()):
            return family
    raise TypeteleError(f"the remote robot's hands match none of the simulator's ({', '.join(families)}); "
                        "the console shows no 3D robot")


class RemoteScene:
    """The local robot model posed from a remote rig's state (see the module docstring).

    Args:
        rig: the remote robot's :class:`~typetele.teleop.rig.Rig` (``arms[s].read_pose()``:
            ``base_T_palm``; ``hands[s].read_joints()``: rad).
        hand: the hand family (``None``: the one whose joints the rig's hands have).
    """

    def __init__(self, rig: Any, *, hand: str | None = None) -> None:
        from typetele.teleop.rig import SimRig

        self.rig = rig
        family = hand or hand_family_of({s: tuple(h.joint_names) for s, h in rig.hands.items()})
        self.sim = SimRig(None, camera=False, hand=family)
        self.model, self.data = self.sim.world.model, self.sim.world.data
        self.lock = threading.Lock()
        self._solved: dict[str, Pose] = {}
        self._q: dict[str, FloatArray] = {}

    def _pose_arm(self, side: str, base_T_palm: Pose) -> None:
        arm = self.sim.world.arms[side]
        last = self._solved.get(side)
        if last is not None:
            turned = 2.0 * np.arccos(min(1.0, abs(float(np.dot(last.quat, base_T_palm.quat)))))
            if np.linalg.norm(base_T_palm.pos - last.pos) < RESOLVE_POS_M and turned < RESOLVE_ROT:
                return
        if side not in self._q:
            arm.place(base_T_palm)  # from home, to convergence
            q = arm.q
        else:
            q, _ = arm.ik.solve(base_T_palm, self._q[side], iterations=TRACK_ITERATIONS)
            arm.reset(q)
        self._q[side], self._solved[side] = q, base_T_palm

    def body_poses(self) -> tuple[FloatArray, FloatArray]:
        """(nbody, 3) m positions and (nbody, 4) wxyz orientations of every body, posed from the latest state."""
        with self.lock:
            for side, arm in self.rig.arms.items():
                if side in self.sim.world.arms:
                    self._pose_arm(side, arm.read_pose())
            for side, hand in self.rig.hands.items():
                if side in self.sim.world.hands:
                    self.sim.world.hands[side].reset(np.asarray(hand.read_joints(), dtype=np.float64))
            mujoco.mj_kinematics(self.model, self.data)
            return self.data.xpos.copy(), self.data.xquat.copy()
