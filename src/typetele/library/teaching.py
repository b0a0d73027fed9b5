"""Kinesthetic teaching: make a new type by moving the robot's fingers by hand.

Each joint runs an admittance law ``M qdd + B qd + K (q - q_rest) = tau_ext`` on its
position target. ``tau_ext`` is estimated from the joint's effort (the PD servo's
current-like torque) and its deviation from the target, with a deadband against
friction and noise: a finger pushed by a person yields and, with ``K = 0``, stays
where it was left. Targets never leave the joint limits: a finger pushed against its
stop holds there instead of winding its target past it. :meth:`AdmittanceTeacher.capture` records the measured posture;
:func:`taught_type` turns a captured stretch and contract into a type.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from typetele.devices.robot import HandDriver
from typetele.errors import TypeteleError
from typetele.library.schema import ManipulationType, parse_type

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class AdmittanceGains:
    """Per-joint virtual dynamics (scalars apply to every joint).

    Attributes:
        mass: virtual inertia, N m s^2/rad.
        damping: virtual damping, N m s/rad (gives the motion its inertia-like smoothness).
        stiffness: pull back to the rest posture, N m/rad (0: the finger stays where left).
        deadband: |tau_ext| below this is ignored, N m.
        max_speed: joint target speed limit, rad/s.
    """

    mass: float = 0.002
    damping: float = 0.05
    stiffness: float = 0.0
    deadband: float = 0.04
    max_speed: float = 2.0


class AdmittanceTeacher:
    """Runs the admittance law on a :class:`HandDriver`; call :meth:`update` at a fixed rate."""

    def __init__(
        self, hand: HandDriver, gains: AdmittanceGains | None = None, *, limits: FloatArray | None = None
    ) -> None:
        """``limits``: (n_joints, 2) rad lower and upper joint limits (default: the driver's ``limits``)."""
        self.hand = hand
        self.gains = gains or AdmittanceGains()
        self.limits = _joint_limits(hand, limits)
        self.target = np.clip(np.asarray(hand.read_joints(), dtype=np.float64), self.limits[:, 0], self.limits[:, 1])
        self.rest = self.target.copy()
        self.velocity = np.zeros_like(self.target)
        self.captures: dict[str, FloatArray] = {}
        hand.command(self.target)

    def external_torque(self) -> FloatArray:
        """(n_joints,) N m estimated external torque: minus the servo effort, deadbanded."""
        tau = -np.asarray(self.hand.read_effort(), dtype=np.float64)
        g = self.gains
        return np.sign(tau) * np.maximum(np.abs(tau) - g.deadband, 0.0)

    def update(self, dt: float) -> FloatArray:
        """One admittance step of ``dt`` s; returns the new target (n_joints,) rad."""
        if dt <= 0:
            raise TypeteleError(f"dt must be positive seconds, got {dt}")
        g = self.gains
        tau = self.external_torque()
        accel = (tau - g.damping * self.velocity - g.stiffness * (self.target - self.rest)) / g.mass
        # semi-implicit Euler, stable for stiff damping: v' = (v + dt a_ext) / (1 + dt B / M)
        self.velocity = (self.velocity + dt * (accel + g.damping * self.velocity / g.mass)) / (
            1 + dt * g.damping / g.mass
        )
        self.velocity = np.clip(self.velocity, -g.max_speed, g.max_speed)
        measured = np.asarray(self.hand.read_joints(), dtype=np.float64)
        # the target leads the measured joints by no more than the servo can hold against a push,
        # and stays inside the joint limits (no wind-up against a stop)
        low, high = self.limits[:, 0], self.limits[:, 1]
        target = np.clip(self.target + dt * self.velocity, measured - 0.3, measured + 0.3)
        self.target = np.clip(target, low, high)
        at_stop = ((self.target <= low) & (self.velocity < 0)) | ((self.target >= high) & (self.velocity > 0))
        self.velocity[at_stop] = 0.0
        self.hand.command(self.target)
        return self.target.copy()

    def capture(self, name: str) -> FloatArray:
        """Record the measured posture under ``name`` (e.g. ``"stretch"``, ``"contract"``)."""
        q = np.asarray(self.hand.read_joints(), dtype=np.float64).copy()
        self.captures[name] = q
        return q


def _joint_limits(hand: HandDriver, limits: FloatArray | None) -> FloatArray:
    """(n_joints, 2) rad joint limits, checked; ``None`` takes the driver's ``limits``."""
    n = len(hand.joint_names)
    if limits is None:
        limits = getattr(hand, "limits", None)
    if limits is None:
        raise TypeteleError(f"kinesthetic teaching needs the hand's joint limits: pass limits=({n}, 2) rad")
    limits = np.asarray(limits, dtype=np.float64)
    if limits.shape != (n, 2) or not np.all(np.isfinite(limits)) or np.any(limits[:, 0] > limits[:, 1]):
        raise TypeteleError(f"joint limits must be finite ({n}, 2) rad pairs low <= high, got shape {limits.shape}")
    return limits


def taught_type(
    *,
    type_id: str,
    name: str,
    category: str,
    description: str,
    attributes: Mapping[str, object],
    hand: str,
    joint_names: tuple[str, ...],
    stretch: FloatArray,
    contract: FloatArray,
    finger_roles: Mapping[str, str] | None = None,
) -> ManipulationType:
    """A single-hand type from taught postures, validated like any type file.

    The mirrored hand (``leap_left`` for ``leap_right`` and back) gets the same angles.
    """
    pair = {
        "stretch": {j: float(v) for j, v in zip(joint_names, stretch, strict=True)},
        "contract": {j: float(v) for j, v in zip(joint_names, contract, strict=True)},
    }
    postures = {hand: pair}
    if hand.startswith("leap_"):
        postures["leap_left" if hand.endswith("right") else "leap_right"] = pair
    data = {
        "id": type_id,
        "name": name,
        "category": category,
        "description": description,
        "attributes": dict(attributes),
        "roles": {"hand": {"finger_roles": dict(finger_roles or {}), "postures": postures}},
    }
    return parse_type(data, source="<taught>")
