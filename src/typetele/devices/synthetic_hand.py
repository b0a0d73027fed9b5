"""A parametric adult human hand that turns per-finger flexion into wrist-frame keypoints.

Each long finger is a planar chain of three phalanges hinged at its knuckle (MCP),
bending towards the palm; the thumb is a chain from its carpometacarpal joint that
bends across the palm. One scalar flexion per finger, 0 (stretched) to 1 (fully
contracted), scales that finger's maximum joint angles. Keypoints follow the usual
21-point order: wrist, then per finger (thumb, index, middle, ring, little) its
four points from the base joint to the tip, so tips are rows 4, 8, 12, 16, 20.

Frames follow :mod:`typetele.devices.hand_input`; a left hand is the right hand
mirrored through the wrist frame's x-z plane.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from typetele.core.rotations import quat_from_rotvec, quat_to_matrix
from typetele.devices.hand_input import N_FINGERS, HandFrame, InputStatus
from typetele.errors import TypeteleError, UnknownNameError
from typetele.robots.fingers import FINGERS, Side

FloatArray = npt.NDArray[np.float64]
N_KEYPOINTS = 21
TIP_ROWS = np.array([4, 8, 12, 16, 20])
Clock = Callable[[], float]


def _thumb_axes(yaw: float, palmar: float) -> tuple[FloatArray, FloatArray]:
    """Thumb direction at rest and its bending direction (across the palm), unit (3,)."""
    u = np.array([np.cos(yaw), np.sin(yaw), -0.25])
    u /= np.linalg.norm(u)
    inward = np.array([np.sin(yaw), -np.cos(yaw), 0.0])  # in the palm plane, towards the little finger
    b = np.cos(palmar) * inward + np.sin(palmar) * np.array([0.0, 0.0, -1.0])
    b -= (b @ u) * u
    return u, b / np.linalg.norm(b)


def thumb_abduction_rotation(thumb: FloatArray, angle: float) -> FloatArray:
    """(3, 3) the turn of ``thumb`` (a right hand's thumb direction, unit (3,)) by ``angle`` rad towards
    the palm side (wrist-frame -z), about the axis square to both."""
    axis = np.cross(thumb, [0.0, 0.0, -1.0])
    norm = float(np.linalg.norm(axis))
    if norm < 1e-9 or not np.isfinite(angle):
        raise TypeteleError(f"thumb abduction needs a thumb out of the palm normal and a finite angle, got {angle}")
    return quat_to_matrix(quat_from_rotvec(axis / norm * angle))


@dataclass(frozen=True, kw_only=True)
class HandGeometry:
    """Bone lengths and joint ranges of a right hand, wrist frame, m and rad.

    Attributes:
        bases: (5, 3) m base joint of each finger (thumb: CMC, others: MCP).
        lengths: (5, 3) m the three segments from the base joint to the tip.
        directions: (5, 3) unit direction of each finger at flexion 0.
        bend: (5, 3) unit direction each finger bends towards (perpendicular to its direction).
        max_flexion: (5, 3) rad joint angles at flexion 1.
    """

    bases: FloatArray
    lengths: FloatArray
    directions: FloatArray
    bend: FloatArray
    max_flexion: FloatArray

    def scaled(self, factor: float) -> HandGeometry:
        """The same hand, every length times ``factor`` (a bigger or smaller operator)."""
        return HandGeometry(
            bases=self.bases * factor,
            lengths=self.lengths * factor,
            directions=self.directions,
            bend=self.bend,
            max_flexion=self.max_flexion,
        )


def adult_hand() -> HandGeometry:
    """An average adult right hand (hand length about 19 cm)."""
    splay = np.radians([0.0, 6.0, 0.0, -6.0, -12.0])
    directions = np.stack([np.cos(splay), np.sin(splay), np.zeros(5)], axis=1)
    bend = np.tile([0.0, 0.0, -1.0], (N_FINGERS, 1))
    directions[0], bend[0] = _thumb_axes(np.radians(45.0), np.radians(50.0))
    return HandGeometry(
        bases=np.array(
            [[0.025, 0.022, -0.012], [0.090, 0.024, 0.0], [0.094, 0.0, 0.0], [0.088, -0.019, 0.0], [0.079, -0.036, 0.0]]
        ),
        lengths=np.array(
            [
                [0.046, 0.032, 0.027],
                [0.041, 0.024, 0.020],
                [0.045, 0.028, 0.021],
                [0.042, 0.027, 0.021],
                [0.034, 0.019, 0.019],
            ]
        ),
        directions=directions,
        bend=bend,
        max_flexion=np.array(
            [[0.55, 0.75, 1.0], [1.45, 1.65, 1.0], [1.45, 1.7, 1.05], [1.45, 1.7, 1.05], [1.45, 1.65, 1.0]]
        ),
    )


ADULT_HAND = adult_hand()

# Named human grasps as per-finger flexion (thumb, index, middle, ring, little), 0..1.
HUMAN_GRASPS: dict[str, tuple[float, ...]] = {
    "stretch": (0.0, 0.0, 0.0, 0.0, 0.0),
    "open": (0.1, 0.1, 0.1, 0.1, 0.1),
    "contract": (1.0, 1.0, 1.0, 1.0, 1.0),
    "fist": (1.0, 1.0, 1.0, 1.0, 1.0),
    "power": (0.8, 0.85, 0.85, 0.85, 0.85),
    "tip_pinch": (0.75, 0.6, 0.0, 0.0, 0.0),
    "tripod": (0.7, 0.55, 0.55, 0.0, 0.0),
    "lateral_pinch": (0.6, 0.9, 0.9, 0.9, 0.9),
    "hook": (0.0, 0.7, 0.7, 0.7, 0.7),
    "point": (0.8, 0.0, 1.0, 1.0, 1.0),
    "relaxed": (0.3, 0.3, 0.35, 0.4, 0.45),
}


def grasp_flexion(name: str) -> FloatArray:
    """(5,) flexion of the named human grasp; unknown names list the valid ones."""
    try:
        return np.array(HUMAN_GRASPS[name], dtype=np.float64)
    except KeyError:
        raise UnknownNameError("human grasp", name, HUMAN_GRASPS) from None


def _as_flexion(flexion: float | npt.ArrayLike | str) -> FloatArray:
    if isinstance(flexion, str):
        return grasp_flexion(flexion)
    f = np.broadcast_to(np.asarray(flexion, dtype=np.float64), (N_FINGERS,))
    if not np.all(np.isfinite(f)):
        raise TypeteleError(f"flexion must be finite numbers in [0, 1], got {f.tolist()}")
    return np.clip(f, 0.0, 1.0)


@dataclass(kw_only=True)
class SyntheticHand:
    """One synthetic hand with optional tremor and glove calibration error.

    Attributes:
        side: which hand; a left hand is the right geometry mirrored.
        geometry: bone lengths and joint ranges.
        tremor_m: amplitude of physiological tremor per keypoint and axis, m.
        tremor_hz: tremor frequency, Hz (8-12 Hz physiologically).
        calibration_error_m: standard deviation of a fixed per-keypoint offset, m,
            as a glove that is not perfectly registered to the hand reports.
        seed: seeds the tremor phases and the calibration offsets.
    """

    side: Side = "right"
    geometry: HandGeometry = field(default_factory=lambda: ADULT_HAND)
    tremor_m: float = 0.0
    tremor_hz: float = 9.0
    calibration_error_m: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        rng = np.random.default_rng(self.seed)
        self._phase = rng.uniform(0.0, 2.0 * np.pi, (N_KEYPOINTS, 3))
        self._freq = self.tremor_hz * rng.uniform(0.9, 1.1, (N_KEYPOINTS, 3))
        self._bias = rng.normal(0.0, self.calibration_error_m, (N_KEYPOINTS, 3)) if self.calibration_error_m else None
        self._mirror = np.array([1.0, -1.0, 1.0]) if self.side == "left" else np.ones(3)

    def keypoints(self, flexion: float | npt.ArrayLike | str, t: float = 0.0, *,
                  thumb_abduction: float = 0.0) -> FloatArray:
        """(21, 3) m wrist-frame keypoints at per-finger ``flexion`` (scalar, (5,) or a grasp name).

        ``t`` (s) is the time the tremor is evaluated at. ``thumb_abduction`` (rad) turns the
        thumb out of the palm's plane towards the palm side (palmar abduction, the way a
        thumb opens in opposition to wrap an object), its bending direction turned with it.
        """
        g = self.geometry
        directions, bend = g.directions, g.bend
        if thumb_abduction:
            turn = thumb_abduction_rotation(directions[0], thumb_abduction)
            directions, bend = directions.copy(), bend.copy()
            directions[0], bend[0] = turn @ directions[0], turn @ bend[0]
        angles = np.cumsum(_as_flexion(flexion)[:, None] * g.max_flexion, axis=1)  # (5, 3)
        steps = g.lengths[..., None] * (
            np.cos(angles)[..., None] * directions[:, None, :] + np.sin(angles)[..., None] * bend[:, None, :]
        )  # (5, 3, 3)
        chain = g.bases[:, None, :] + np.concatenate([np.zeros((N_FINGERS, 1, 3)), np.cumsum(steps, axis=1)], axis=1)
        points = np.concatenate([np.zeros((1, 3)), chain.reshape(-1, 3)], axis=0)
        if self.tremor_m:
            points = points + self.tremor_m * np.sin(2.0 * np.pi * self._freq * t + self._phase)
        if self._bias is not None:
            points = points + self._bias
        return points * self._mirror

    def fingertips(self, flexion: float | npt.ArrayLike | str, t: float = 0.0, *,
                   thumb_abduction: float = 0.0) -> FloatArray:
        """(5, 3) m wrist-frame fingertips, fingers in ``FINGERS`` order (see :meth:`keypoints`)."""
        return self.keypoints(flexion, t, thumb_abduction=thumb_abduction)[TIP_ROWS]


# A script gives each hand's flexion at time t (s since start): ((5,) left, (5,) right).
FlexionScript = Callable[[float], tuple[FloatArray, FloatArray]]


def constant_script(
    left: float | npt.ArrayLike | str = 0.0, right: float | npt.ArrayLike | str | None = None
) -> FlexionScript:
    """Both hands held still (``right`` defaults to ``left``)."""
    fl = _as_flexion(left)
    fr = fl if right is None else _as_flexion(right)
    return lambda t: (fl, fr)


def sweep_script(period_s: float = 2.0, phase_per_finger: float = 0.4) -> FlexionScript:
    """Every finger opening and closing smoothly, 0..1, fingers and hands out of phase."""
    offsets = phase_per_finger * np.arange(N_FINGERS)

    def script(t: float) -> tuple[FloatArray, FloatArray]:
        w = 2.0 * np.pi * t / period_s
        return 0.5 - 0.5 * np.cos(w + offsets), 0.5 - 0.5 * np.cos(w + offsets + 1.0)

    return script


def calibration_script(settle_s: float, window_s: float) -> FlexionScript:
    """An operator following the calibration procedure: stretched, then contracted.

    The hand is stretched for ``settle_s + window_s`` seconds, then contracted.
    """
    stretch, contract = grasp_flexion("stretch"), grasp_flexion("contract")

    def script(t: float) -> tuple[FloatArray, FloatArray]:
        pose = stretch if t < settle_s + window_s else contract
        return pose, pose

    return script


class SyntheticHandInput:
    """A :class:`HandInput` of two synthetic hands following a flexion script.

    There is no thread: ``latest()`` evaluates the script at the clock's time.
    """

    def __init__(
        self,
        script: FlexionScript,
        *,
        left: SyntheticHand | None = None,
        right: SyntheticHand | None = None,
        clock: Clock | None = None,
    ) -> None:
        import time

        self.script = script
        self.left = left if left is not None else SyntheticHand(side="left")
        self.right = right if right is not None else SyntheticHand(side="right")
        self._clock = clock or time.monotonic
        self._t0: float | None = None
        self._frames = 0

    def start(self) -> None:
        self._t0 = self._clock()

    def stop(self) -> None:
        self._t0 = None

    def frame_at(self, t: float) -> HandFrame:
        """The sample ``t`` seconds after the script's start (no clock involved)."""
        fl, fr = self.script(t)
        return HandFrame.from_hands(t, left=self.left.fingertips(fl, t), right=self.right.fingertips(fr, t))

    def latest(self) -> HandFrame | None:
        if self._t0 is None:
            return None
        self._frames += 1
        return self.frame_at(self._clock() - self._t0)

    def status(self) -> InputStatus:
        running = self._t0 is not None
        return InputStatus(frames=self._frames, dropped=0, age_s=0.0 if running else None, stale=not running)


def synthetic_stream(
    n_frames: int, *, rate_hz: float = 100.0, script: FlexionScript | None = None, tremor_m: float = 0.0, seed: int = 0
) -> list[HandFrame]:
    """``n_frames`` bimanual samples at ``rate_hz`` (a sweep by default), for tests and benchmarks."""
    source = SyntheticHandInput(
        script or sweep_script(),
        left=SyntheticHand(side="left", tremor_m=tremor_m, seed=seed),
        right=SyntheticHand(side="right", tremor_m=tremor_m, seed=seed + 1),
    )
    return [source.frame_at(i / rate_hz) for i in range(n_frames)]


__all__ = [
    "ADULT_HAND",
    "FINGERS",
    "HUMAN_GRASPS",
    "HandGeometry",
    "SyntheticHand",
    "SyntheticHandInput",
    "calibration_script",
    "constant_script",
    "grasp_flexion",
    "sweep_script",
    "synthetic_stream",
]
