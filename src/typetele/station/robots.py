"""What a robot station drives: the simulated robot in real time, or the real devices of a rig file."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from typetele.teleop.rig import Rig


@dataclass
class StationRobot:
    """A started rig (its ``workspace`` boxes are the station's too), what to call it, and how to stop it."""

    rig: Rig
    name: str
    close: Callable[[], None]


def open_station_robot(robot: str, *, task: str | None = None, seed: int = 0, camera: bool = True,
                       width: int = 640, height: int = 480, camera_hz: float = 15.0,
                       fake_arms: bool = False) -> StationRobot:
    """``robot``: ``"sim"`` (the task's scene, or the bare robot, stepped in real time) or a rig file (TOML).

    ``fake_arms`` serves a rig's arms from the Kortex bridge's simulated arm (a rig without arms).
    """
    if robot == "sim":
        from typetele.station.realtime_sim import RealtimeSim

        sim = RealtimeSim(task, seed=seed, camera=camera, width=width, height=height, camera_hz=camera_hz)
        rig = sim.start()
        return StationRobot(rig, f"simulated robot ({task or 'bare scene'})", sim.stop)
    from typetele.devices.rig_file import load_rig
    from typetele.teleop.hardware_rig import HardwareRig

    spec = load_rig(Path(robot))
    hardware = HardwareRig(spec, fake_arms=fake_arms, camera=camera)
    rig = hardware.start()
    return StationRobot(rig, f"rig {spec.name}", hardware.stop)
