"""The baseline: vector retargeting with the ``dex-retargeting`` package on our hand models.

The kinematic model is built by pinocchio from the same MJCF the rest of TypeTele
uses (the registry's palm-framed hand with its ``tip_<finger>`` sites), so both
mappers drive one model with one joint order. The optimisation is dex-retargeting's
own :class:`VectorOptimizer` + :class:`SeqRetargeting` with its LEAP teleoperation
settings: palm-to-fingertip vectors, scaling 1.6, low-pass alpha 0.2.

Human wrist-frame vectors are rotated into the robot palm frame by
:func:`palm_R_wrist`, found from the model: the fingers' pointing direction at
zero joint angles, the direction towards the thumb, and the hand's side.
"""

from __future__ import annotations

import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt

from typetele.devices.hand_input import HandFrame, side_index
from typetele.errors import TypeteleError
from typetele.mapping.base import JointTargets, MappedHands
from typetele.mapping.errors import MappingError
from typetele.mapping.interpolation import DEFAULT_HANDS
from typetele.robots.fingers import FINGERS
from typetele.robots.hands import HandModel, build_hand_spec

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class RetargetingSettings:
    """Vector-retargeting settings (dex-retargeting's ``leap_hand_*.yml`` teleop values)."""

    scaling: float = 1.6
    low_pass_alpha: float = 0.2
    huber_delta: float = 0.02
    norm_delta: float = 4e-3
    origin_body: str = "palm"


LEAP_SETTINGS = RetargetingSettings()


def _require_dex_retargeting() -> Any:
    try:
        import pinocchio
        from dex_retargeting import optimizer, optimizer_utils, robot_wrapper, seq_retarget
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise TypeteleError(
            f"the retargeting baseline needs dex-retargeting and pinocchio ({exc}); "
            "install them with `pip install dex-retargeting pin`"
        ) from exc
    return pinocchio, optimizer, optimizer_utils, robot_wrapper, seq_retarget


def palm_R_wrist(hand: HandModel) -> FloatArray:
    """(3, 3) rotation taking human wrist-frame vectors into ``hand``'s palm frame.

    Both frames are described by (pointing, towards-thumb, dorsal) directions: the
    human ones by convention (see :mod:`typetele.devices.hand_input`), the robot's
    from its model at zero joint angles: fingertip minus finger base, averaged over
    the non-thumb fingers; the first minus the last non-thumb fingertip; and the
    cross product whose sign the hand's side fixes.
    """
    data = mujoco.MjData(hand.model)
    mujoco.mj_kinematics(hand.model, data)
    tips = data.site_xpos[hand.tip_site_ids]
    long_fingers = [i for i, f in enumerate(hand.fingers) if f != "thumb"]
    if len(long_fingers) < 2:
        raise MappingError(f"{hand.name}: vector retargeting needs at least two non-thumb fingers")
    pointing = np.zeros(3)
    for i in long_fingers:
        first_joint = hand.finger_joints[hand.fingers[i]][0]
        joint_id = hand.model.joint(hand.joint_names[first_joint]).id
        pointing += tips[i] - data.xanchor[joint_id]
    thumbward = tips[long_fingers[0]] - tips[long_fingers[-1]]
    right = hand.spec.side == "right"

    def triad(d: FloatArray, t: FloatArray) -> FloatArray:
        d = d / np.linalg.norm(d)
        t = t - (t @ d) * d
        t /= np.linalg.norm(t)
        n = np.cross(d, t) if right else np.cross(t, d)
        return np.stack([d, t, n], axis=1)

    robot = triad(pointing, thumbward)
    human = triad(np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0 if right else -1.0, 0.0]))
    u, _, vt = np.linalg.svd(robot @ human.T)
    return u @ vt


class _HandRetargeter:
    """dex-retargeting for one hand; targets in the hand model's joint order."""

    def __init__(self, hand: HandModel, settings: RetargetingSettings, tmp: Path) -> None:
        pin, optimizer, optimizer_utils, robot_wrapper, seq_retarget = _require_dex_retargeting()
        xml = tmp / f"{hand.name}.xml"
        xml.write_text(build_hand_spec(hand.name).to_xml(), encoding="utf-8")
        model = pin.buildModelFromMJCF(str(xml))

        class MJCFRobot(robot_wrapper.RobotWrapper):  # type: ignore[misc, name-defined]
            """dex-retargeting's robot wrapper around a pinocchio model built from MJCF."""

            def __init__(self, pin_model: Any) -> None:
                self.model = pin_model
                self.data = pin_model.createData()
                self.q0 = pin.neutral(pin_model)

            def get_link_index(self, name: str) -> int:
                index = self.model.getFrameId(name)
                if index >= self.model.nframes:
                    raise MappingError(f"{hand.name}: no frame {name!r} in the pinocchio model")
                return int(index)

        robot = MJCFRobot(model)
        self.fingers = [f for f in hand.fingers if f in FINGERS]
        self.human_rows = np.array([FINGERS.index(f) for f in self.fingers])
        tasks = [f"tip_{f}" for f in self.fingers]
        indices = np.array([[0] * len(tasks), [1 + FINGERS.index(f) for f in self.fingers]])
        opt = optimizer.VectorOptimizer(
            robot,
            list(hand.joint_names),
            target_origin_link_names=[settings.origin_body] * len(tasks),
            target_task_link_names=tasks,
            target_link_human_indices=indices,
            scaling=settings.scaling,
            huber_delta=settings.huber_delta,
            norm_delta=settings.norm_delta,
        )
        self._settings = settings
        self._filter_cls = optimizer_utils.LPFilter
        self.retargeting = seq_retarget.SeqRetargeting(
            opt, has_joint_limits=True, lp_filter=optimizer_utils.LPFilter(settings.low_pass_alpha)
        )
        pin_names = list(robot.dof_joint_names)
        self._to_model = np.array([pin_names.index(n) for n in hand.joint_names])
        self._rotation = palm_R_wrist(hand)
        self._hand = hand
        self._fixed = np.array([], dtype=np.float32)

    def __call__(self, tips: FloatArray) -> FloatArray:
        """(n_joints,) rad from (5, 3) m wrist-frame fingertips."""
        vectors = tips[self.human_rows] @ self._rotation.T
        q = self.retargeting.retarget(vectors, fixed_qpos=self._fixed)
        return self._hand.clip(np.asarray(q, dtype=np.float64)[self._to_model])

    def reset(self) -> None:
        self.retargeting.reset()
        self.retargeting.filter = self._filter_cls(self._settings.low_pass_alpha)


class VectorRetargetingMapper(MappedHands):
    """The dex-retargeting baseline behind :class:`~typetele.mapping.base.HandMapper`.

    Types do not exist for it: ``set_type`` only records the id. A missing hand holds
    its last targets.
    """

    name = "dex_retargeting"

    def __init__(
        self, *, hands: Mapping[str, str] | None = None, settings: RetargetingSettings = LEAP_SETTINGS
    ) -> None:
        super().__init__(dict(hands or DEFAULT_HANDS))
        with tempfile.TemporaryDirectory(prefix="typetele-retarget-") as tmp:
            self._retargeters = {s: _HandRetargeter(m, settings, Path(tmp)) for s, m in self._models.items()}
        self._last = {s: (m.joint_limits.mean(axis=1)) for s, m in self._models.items()}
        self.type_id: str | None = None

    def set_type(self, type_id: str) -> None:
        self.type_id = type_id

    def reset(self) -> None:
        for side, retargeter in self._retargeters.items():
            retargeter.reset()
            self._last[side] = self._models[side].joint_limits.mean(axis=1)

    def map(self, frame: HandFrame) -> JointTargets:
        for side, retargeter in self._retargeters.items():
            i = side_index(side)
            if frame.valid[i] and np.all(np.isfinite(frame.tips[i])):
                self._last[side] = retargeter(frame.tips[i])
        q = np.concatenate([self._last[s] for s in self._models])
        return JointTargets(q, self._slices, None, frame.timestamp)
