"""A :class:`~typetele.teleop.rig.Rig` of real devices built from a rig file.

:class:`HardwareRig` starts the two LEAP hands, the two Kinova bridges and the
RealSense camera that a :class:`~typetele.devices.rig_file.RigSpec` describes, and stops
them together (arms first). A device that fails to start stops the ones already started.
"""

from __future__ import annotations

import contextlib
import logging
from typing import Any

from typetele.devices.errors import RigFileError
from typetele.devices.rig_file import RigSpec
from typetele.robots.fingers import SIDES
from typetele.teleop.rig import Rig

log = logging.getLogger(__name__)


class HardwareRig:
    """The devices of ``spec``, started by :meth:`start` (which returns the :class:`Rig`) and ended by :meth:`stop`.

    Args:
        spec: the rig file's contents; it must have both hands and both arms.
        fake_arms: serve each arm from the bridge's simulated Kortex (``bridge.py --fake``), to try
            a rig without the arms.
        camera: start the camera when the rig has one.
    """

    def __init__(self, spec: RigSpec, *, fake_arms: bool = False, camera: bool = True) -> None:
        missing = [f"hands.{s}" for s in SIDES if s not in spec.hands] + [f"arms.{s}" for s in SIDES
                                                                           if s not in spec.arms]
        if missing:
            raise RigFileError(spec.source, missing[0], f"a session needs both hands and both arms; missing "
                                                        f"{', '.join(missing)}")
        self.spec = spec
        self.fake_arms = fake_arms
        self.use_camera = camera and spec.camera is not None
        self.hands: dict[str, Any] = {}
        self.arms: dict[str, Any] = {}
        self.camera: Any = None
        self.rig: Rig | None = None
        #: side -> the rig file's ``arms.<side>.workspace`` box (base frame); a side without one gets the
        #: session's default box (the simulated table's), which the session reports.
        self.workspace = {s: spec.arms[s].workspace for s in SIDES if spec.arms[s].workspace is not None}

    def start(self) -> Rig:
        from typetele.devices.kinova.client import KinovaArm
        from typetele.devices.leap.driver import LeapHandDriver

        try:
            for side in SIDES:
                h = self.spec.hands[side]
                self.hands[side] = LeapHandDriver(h.port, joint_map=h.joint_map, variant=h.variant,
                                                  current_limit_ma=h.current_limit_ma, limits=h.joint_limits).start()
            for side in SIDES:
                a = self.spec.arms[side]
                self.arms[side] = KinovaArm.spawn(a.ip, python=a.bridge_python, username=a.username,
                                                  password=a.password, watchdog_s=a.watchdog_s,
                                                  fake=self.fake_arms, name=f"{side} arm")
            if self.use_camera:
                from typetele.devices.realsense import RealSenseCamera

                c = self.spec.camera
                assert c is not None
                self.camera = RealSenseCamera(c.serial, depth_size=c.depth_size, color_size=c.color_size, fps=c.fps,
                                              world_T_camera=c.world_T_camera, depth_range=c.depth_range).start()
        except BaseException:
            self.stop()
            raise
        self.rig = Rig(
            arms=dict(self.arms), hands=dict(self.hands),
            hand_limits={s: self.spec.hands[s].joint_limits for s in SIDES},
            world_T_base={s: self.spec.arms[s].world_T_base for s in SIDES},
            camera=self.camera,
            workspace=dict(self.workspace) or None,
        )
        return self.rig

    def stop(self) -> None:
        """Arms first (``Stop()`` and the bridges end), then the hands (torque off), then the camera."""
        for group in (self.arms, self.hands):
            for side, device in list(group.items()):
                end = getattr(device, "close", None) or device.stop  # KinovaArm.close, LeapHandDriver.stop
                try:
                    end()
                except Exception as exc:  # keep stopping the others
                    log.error("stopping the %s %s failed: %s", side, type(device).__name__, exc)
                group.pop(side)
        if self.camera is not None:
            with contextlib.suppress(Exception):
                self.camera.stop()
            self.camera = None
        self.rig = None

    def __enter__(self) -> Rig:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
