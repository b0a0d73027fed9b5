"""From wrist samples to arm targets.

A :class:`~typetele.devices.wrist_input.WristFrame` gives each hand's target wrist
pose in the robot's world frame (a VR source has already applied its clutch and
registration). :class:`WristMapping` turns it into each arm's ``base_T_palm``; its
``world_T_input`` is identity for those sources and lets a source in another frame
be registered once.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from typetele.devices.robot import Pose
from typetele.devices.wrist_input import WristFrame


def wrist_pose(frame: WristFrame, side: str) -> Pose | None:
    """The wrist pose of ``side`` in ``frame``, or ``None`` when that wrist is not tracked."""
    return frame.left if side == "left" else frame.right


@dataclass(frozen=True)
class WristMapping:
    """Input-frame wrist poses to arm targets.

    Attributes:
        world_T_base: side -> the arm's base in the world.
        world_T_input: the input frame in the world (identity for world-frame sources).
    """

    world_T_base: Mapping[str, Pose]
    world_T_input: Pose = field(default_factory=Pose.identity)

    def __post_init__(self) -> None:
        base_T_input = {s: p.inverse().compose(self.world_T_input) for s, p in self.world_T_base.items()}
        object.__setattr__(self, "_base_T_input", base_T_input)

    def target(self, side: str, input_T_palm: Pose) -> Pose:
        """``base_T_palm`` of ``side``'s arm for the wrist pose ``input_T_palm``."""
        return self._base_T_input[side].compose(input_T_palm)  # type: ignore[attr-defined]


__all__ = ["WristFrame", "WristMapping", "wrist_pose"]
