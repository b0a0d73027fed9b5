"""Teleoperation: the Session (inputs -> type-guided mapping -> controllers -> robot), plan stepping,
commands, the scripted operator and the demo. Heavy modules (the simulation) load on demand."""

from __future__ import annotations

from typetele.teleop.commands import KEY_BINDINGS, Command, CommandParser, CommandQueue
from typetele.teleop.plan_runner import PlanRunner, TypeChange
from typetele.teleop.rig import Rig, SimRig
from typetele.teleop.session import Session, SessionConfig, SessionEvent, type_mappers
from typetele.teleop.slots import DeviceHealth, DeviceThread, Slot

__all__ = [
    "KEY_BINDINGS",
    "Command",
    "CommandParser",
    "CommandQueue",
    "DeviceHealth",
    "DeviceThread",
    "PlanRunner",
    "Rig",
    "Session",
    "SessionConfig",
    "SessionEvent",
    "SimRig",
    "Slot",
    "TypeChange",
    "type_mappers",
]
