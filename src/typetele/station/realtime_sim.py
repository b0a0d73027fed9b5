"""The simulated robot of a robot station: physics stepped on wall-clock time by a thread of its own.

A robot station has no session loop to advance the simulation, so
:class:`RealtimeSim` steps it: every arm servo period (10 ms) it runs the physics up to
the wall clock. The rig it hands out has ``advance=None`` (its world moves on its own,
as a real robot's does) and a camera that returns the newest frame rendered.
"""

from __future__ import annotations

import contextlib
import dataclasses
import threading
import time
from typing import Any

from typetele.devices.errors import DeviceError
from typetele.devices.robot import CameraIntrinsics, RGBDFrame
from typetele.teleop.rig import Rig

MAX_CATCH_UP_S = 0.1  # a stall longer than this is not replayed: simulated time falls behind instead


class LatestFrameCamera:
    """A :class:`~typetele.devices.robot.Camera` holding the newest frame another thread rendered."""

    def __init__(self, intrinsics: CameraIntrinsics) -> None:
        self._intrinsics = intrinsics
        self._frame: RGBDFrame | None = None
        self.frames = 0

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self._intrinsics

    def put(self, frame: RGBDFrame) -> None:
        self._frame = frame
        self.frames += 1

    def read(self) -> RGBDFrame | None:  # type: ignore[override]
        """The newest frame, ``None`` before the first."""
        return self._frame


class RealtimeSim:
    """The simulated bimanual robot (a task's scene, or the bare robot) in real time.

    The physics thread builds the scene and steps it; the camera thread renders a copy
    of the state (taken under :attr:`lock`) with a GL context of its own, so a slow
    render never stalls the arms. :meth:`start` returns once the first frame is drawn.

    Args:
        task: a task name of :mod:`typetele.sim.tasks`, or ``None``.
        seed: places the task's objects.
        camera: render RGB-D frames at ``camera_hz``.
        width, height: camera image size, px.
        camera_hz: frames per second.
    """

    def __init__(self, task: str | None = None, *, seed: int = 0, camera: bool = True, width: int = 640,
                 height: int = 480, camera_hz: float = 15.0) -> None:
        self.task_name, self.seed = task, seed
        self.use_camera, self.width, self.height, self.camera_hz = camera, width, height, camera_hz
        self.rig: Rig | None = None
        self.sim: Any = None
        self.camera: LatestFrameCamera | None = None
        self.lock = threading.Lock()
        self.lag_s = 0.0  # simulated time given up to stalls
        self.steps = 0
        self.error: BaseException | None = None
        self.camera_error: BaseException | None = None
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._threads: list[threading.Thread] = []

    def start(self, timeout: float = 60.0) -> Rig:
        """Build the scene on the physics thread and start stepping (and rendering); the rig to drive."""
        physics = threading.Thread(target=self._run, name="station-sim", daemon=True)
        self._threads.append(physics)
        physics.start()
        if not self._ready.wait(timeout):
            self.stop()
            raise DeviceError(f"the simulated robot was not built within {timeout:.0f} s")
        if self.error is not None:
            raise DeviceError(f"the simulated robot failed to start: {self.error}") from self.error
        if self.use_camera:  # built before anyone drives: the first frame (the context, the meshes) is slow
            first = threading.Event()
            render = threading.Thread(target=self._render, args=(first,), name="station-sim-camera", daemon=True)
            self._threads.append(render)
            render.start()
            first.wait(timeout)
        assert self.rig is not None
        return self.rig

    @property
    def time(self) -> float:
        """Simulated time, s."""
        return self.sim.time if self.sim is not None else 0.0

    def _build(self) -> None:
        from typetele.teleop.rig import SimRig

        task = None
        if self.task_name is not None:
            from typetele.sim.tasks import make_task

            task = make_task(self.task_name)
        self.sim = SimRig(task, camera=False)
        self.sim.reset(self.seed)
        if self.use_camera:
            from typetele.sim.camera import l515_intrinsics

            self.camera = LatestFrameCamera(l515_intrinsics(self.width, self.height))
        self.rig = dataclasses.replace(self.sim.rig, camera=self.camera, camera_inline=False, advance=None,
                                       clock=None)

    def _run(self) -> None:
        try:
            self._build()
        except BaseException as exc:  # reported by start()
            self.error = exc
            self._ready.set()
            return
        self._ready.set()
        from typetele.sim import constants as C

        period = C.TIMESTEP * C.ARM_SERVO_DECIMATION
        world = self.sim.world
        origin = time.monotonic() - world.time
        try:
            while not self._stop.is_set():
                behind = (time.monotonic() - origin) - world.time
                if behind > MAX_CATCH_UP_S:  # a stall (a busy CPU): do not replay it all at once
                    origin += behind - period
                    self.lag_s += behind - period
                    behind = period
                steps = int(behind / C.TIMESTEP) // C.ARM_SERVO_DECIMATION * C.ARM_SERVO_DECIMATION
                if steps > 0:
                    with self.lock:
                        world.step(steps)
                    self.steps += steps
                self._stop.wait(max(0.0, origin + world.time + period - time.monotonic()))
        except BaseException as exc:  # the station's watchdog and state thread see the arms go quiet
            self.error = exc

    def _copy_state(self, data: Any) -> None:
        src = self.sim.world.data
        with self.lock:
            data.time = src.time
            data.qpos[:] = src.qpos
            data.qvel[:] = src.qvel
            data.mocap_pos[:] = src.mocap_pos
            data.mocap_quat[:] = src.mocap_quat

    def _render(self, first: threading.Event) -> None:
        import mujoco

        from typetele.sim.camera import SimCamera

        assert self.camera is not None
        model = self.sim.world.model
        data = mujoco.MjData(model)
        camera = None
        period = 1.0 / self.camera_hz
        try:
            self._copy_state(data)
            mujoco.mj_forward(model, data)
            camera = SimCamera(model, data, width=self.width, height=self.height, clock=lambda: float(data.time),
                               quality=False)
            deadline = time.monotonic()
            while not self._stop.is_set():
                self._copy_state(data)
                mujoco.mj_kinematics(model, data)
                mujoco.mj_camlight(model, data)
                self.camera.put(camera.read())
                first.set()
                deadline = max(deadline + period, time.monotonic())
                self._stop.wait(deadline - time.monotonic())
        except Exception as exc:  # the camera is not safety-critical: the station sees no new frames
            self.camera_error = exc
        finally:
            first.set()
            if camera is not None:
                with contextlib.suppress(Exception):
                    camera.close()

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout)
        self._threads.clear()
