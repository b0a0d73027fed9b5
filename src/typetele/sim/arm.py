"""The simulated Gen3 arm: follows Cartesian twists through damped least-squares IK.

Each servo update integrates the commanded twist (base frame) into a target tool
pose, solves IK on an arm-only copy of the model (warm-started, with a null-space
pull to the home posture) and writes the joint angles to the arm's position
actuators. Gravity is compensated as on the real arm; objects and hands are fully
dynamic.
"""

from __future__ import annotations

import threading

import mujoco
import numpy as np
import numpy.typing as npt

from typetele.core.pose import Pose
from typetele.core.rotations import orientation_error, quat_from_rotvec, quat_mul, quat_normalize
from typetele.errors import TypeteleError
from typetele.robots.arm import FLANGE_SITE, build_arm_spec, load_arm
from typetele.robots.fingers import Side
from typetele.sim import constants as C
from typetele.sim.world import WRIST_SITE, prefix

FloatArray = npt.NDArray[np.float64]
TOOL_SITE = "tool"
MAX_LEAD_POS = 0.03  # m, how far the integrated target may run ahead of the measured pose
MAX_LEAD_ROT = 0.2  # rad


def flange_T_palm(side: Side) -> Pose:
    """Where the palm (tool) frame sits on the flange."""
    return Pose(C.HAND_MOUNT_POS[side], C.HAND_MOUNT_QUAT)


class ArmIK:
    """Damped least-squares IK of the Gen3 tool frame in its base frame.

    Args:
        side: which hand is mounted (the tool offset differs by mirror image).
        damping: DLS damping, (m or rad).
        nullspace_gain: pull towards ``home`` in the Jacobian's null space, 1/iteration.
    """

    def __init__(self, side: Side, *, damping: float = 0.03, nullspace_gain: float = 0.05) -> None:
        spec = build_arm_spec()
        flange = spec.site(FLANGE_SITE)
        tool = Pose(flange.pos, flange.quat).compose(flange_T_palm(side))
        flange.parent.add_site(name=TOOL_SITE, pos=tool.pos, quat=tool.quat)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.site = self.model.site(TOOL_SITE).id
        self.limits = load_arm().joint_limits
        self.damping = damping
        self.nullspace_gain = nullspace_gain
        self.home = C.ARM_HOME_Q.copy()
        self._jac = np.zeros((6, self.model.nv))

    def fk(self, q: FloatArray) -> Pose:
        """``base_T_tool`` at joint angles ``q`` (7,) rad."""
        self.data.qpos[:] = q
        mujoco.mj_kinematics(self.model, self.data)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, self.data.site_xmat[self.site])
        return Pose(self.data.site_xpos[self.site].copy(), quat)

    def solve(self, target: Pose, q: FloatArray, iterations: int = 3) -> tuple[FloatArray, float]:
        """Joint angles (7,) rad near ``q`` that bring the tool towards ``target``; and the position error, m."""
        q = np.asarray(q, dtype=np.float64).copy()
        error = np.inf
        for _ in range(iterations):
            current = self.fk(q)
            mujoco.mj_comPos(self.model, self.data)
            mujoco.mj_jacSite(self.model, self.data, self._jac[:3], self._jac[3:], self.site)
            e = np.concatenate([target.pos - current.pos, orientation_error(current.quat, target.quat)])
            error = float(np.linalg.norm(e[:3]))
            jac = self._jac
            jjt = jac @ jac.T + self.damping**2 * np.eye(6)
            dq = jac.T @ np.linalg.solve(jjt, e)
            pinv = jac.T @ np.linalg.solve(jjt, np.eye(6))
            dq += (np.eye(self.model.nv) - pinv @ jac) @ (self.nullspace_gain * (self.home - q))
            q = np.clip(q + dq, self.limits[:, 0], self.limits[:, 1])
        return q, error


class SimArm:
    """:class:`~typetele.core.drivers.StoppableArmDriver` for one simulated arm (thread-safe commands).

    ``send_twist``, ``read_pose`` and ``stop`` may be called from any thread; ``servo``,
    ``sync`` and ``reset`` are called by :class:`~typetele.sim.world.World` on the
    simulation thread.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, side: Side) -> None:
        self.side = side
        self.model, self.data = model, data
        p = prefix(side)
        self.joint_names = tuple(f"{p}joint_{i}" for i in range(1, 8))
        self._qadr = np.array([model.joint(n).qposadr[0] for n in self.joint_names])
        self._dofadr = np.array([model.joint(n).dofadr[0] for n in self.joint_names])
        self._act = np.array([model.actuator(n).id for n in self.joint_names])
        self._tool_site = model.site(f"{p}hand_{WRIST_SITE}").id
        self.world_T_base = Pose(C.ARM_BASE_POS[side] + np.array([0, 0, C.ARM_MOUNT_HEIGHT]), [1, 0, 0, 0])
        self.ik = ArmIK(side)
        self._lock = threading.Lock()
        self._twist = np.zeros(6)
        self._pose = Pose.identity()
        self._target = Pose.identity()
        self._q_ik = C.ARM_HOME_Q.copy()
        self._hold = False

    # ------------------------------------------------------------ ArmDriver
    def send_twist(self, linear: FloatArray, angular: FloatArray) -> None:
        twist = np.concatenate([np.asarray(linear, dtype=np.float64).reshape(-1),
                                np.asarray(angular, dtype=np.float64).reshape(-1)])
        if twist.shape != (6,) or not np.all(np.isfinite(twist)):
            raise TypeteleError(f"twist must be finite linear (3,) m/s and angular (3,) rad/s, got {twist}")
        with self._lock:
            self._twist = twist

    def read_pose(self) -> Pose:
        with self._lock:
            return self._pose

    def stop(self) -> None:
        """Zero the twist and, at the next servo update, hold the joints where they are (as Kinova's
        ``Base.Stop()`` brakes the arm): the integrated target, which may lead the arm, is dropped."""
        with self._lock:
            self._twist = np.zeros(6)
            self._hold = True

    # ------------------------------------------------------------ simulation side
    @property
    def q(self) -> FloatArray:
        """Measured joint angles, (7,) rad."""
        return self.data.qpos[self._qadr].copy()

    def reset(self, q: FloatArray | None = None) -> None:
        """Put the arm at ``q`` (default home) with zero twist and its target on the measured pose."""
        q = C.ARM_HOME_Q if q is None else np.asarray(q, dtype=np.float64)
        self.data.qpos[self._qadr] = q
        self.data.qvel[self._dofadr] = 0.0
        self.data.ctrl[self._act] = q
        self._q_ik = q.copy()
        with self._lock:
            self._twist = np.zeros(6)
            self._hold = False
        self._target = self.ik.fk(q)

    def place(self, tool: Pose, *, frame: str = "base") -> None:
        """Teleport the arm so its tool is at ``tool`` (in the ``"base"`` or ``"world"`` frame), by IK from home."""
        base_T_tool = self.world_T_base.inverse().compose(tool) if frame == "world" else tool
        q = C.ARM_HOME_Q.copy()
        for _ in range(60):
            q, err = self.ik.solve(base_T_tool, q, iterations=5)
            if err < 1e-4:
                break
        self.reset(q)

    def sync(self) -> None:
        """Copy the measured tool pose out of the simulation (for ``read_pose``)."""
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, self.data.site_xmat[self._tool_site])
        world_T_tool = Pose(self.data.site_xpos[self._tool_site].copy(), quat)
        with self._lock:
            self._pose = self.world_T_base.inverse().compose(world_T_tool)

    def servo(self, dt: float) -> None:
        """Integrate the twist over ``dt`` s into the target pose and send IK joint targets."""
        with self._lock:
            twist, measured, hold = self._twist.copy(), self._pose, self._hold
            self._hold = False
        if hold:  # stop(): servo the joints to where they are now, the target to the measured pose
            self._q_ik = self.q
            self._target = measured
            self.data.ctrl[self._act] = self._q_ik
            return
        pos = self._target.pos + twist[:3] * dt
        quat = quat_normalize(quat_mul(quat_from_rotvec(twist[3:] * dt), self._target.quat))
        # anti wind-up: the target never runs far ahead of the measured pose
        lead = pos - measured.pos
        norm = float(np.linalg.norm(lead))
        if norm > MAX_LEAD_POS:
            pos = measured.pos + lead * (MAX_LEAD_POS / norm)
        rot_lead = orientation_error(measured.quat, quat)
        angle = float(np.linalg.norm(rot_lead))
        if angle > MAX_LEAD_ROT:
            quat = quat_mul(quat_from_rotvec(rot_lead * (MAX_LEAD_ROT / angle)), measured.quat)
        self._target = Pose(pos, quat)
        self._q_ik, _ = self.ik.solve(self._target, self._q_ik)
        self.data.ctrl[self._act] = self._q_ik
