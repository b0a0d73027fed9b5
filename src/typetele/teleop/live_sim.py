"""The simulated robot for a real-time session: physics on the session's loop, everything else on its own thread.

A real-time session steps the physics from its main loop (``rig.advance``), while the
arm controllers, the camera, the recorder, the browser console and MuJoCo's viewer
run on threads of their own. :class:`LiveSim` holds one lock around each physics
advance; readers take it only to copy what they need (body poses, the state a
camera frame is drawn from), never for a render. :class:`SnapshotCamera` renders a
private copy of the state on its own thread, so a 40 ms render never holds up the
control loop.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.devices.robot import CameraIntrinsics, RGBDFrame
from typetele.errors import TypeteleError
from typetele.teleop.rig import Rig, SimRig

FloatArray = npt.NDArray[np.float64]


# Mesa's software renderer (llvmpipe, where there is no GPU) rasterises on one worker
# thread per core by default: a render then takes every core for tens of ms and the
# glove's path waits for one. 0 renders on the calling thread alone (about 10% slower here).
SOFTWARE_RENDER_THREADS = "0"


class LiveSim:
    """A :class:`SimRig` made safe to read from several threads while the session loop steps it.

    Args:
        task: a task from :mod:`typetele.sim.tasks` (its scene and object placement), or ``None``.
        seed: places the task's objects.
        camera: give the rig a :class:`SnapshotCamera` (for recording and the console's point cloud);
            it starts rendering at once.
        width, height: camera image size, px.
        camera_hz: the camera's frame rate, Hz.
        fast_render: the camera's fast mode (see :class:`~typetele.sim.camera.SimCamera`).
    """

    def __init__(self, task: object | None = None, *, seed: int = 0, camera: bool = True, width: int = 640,
                 height: int = 480, camera_hz: float = 15.0, fast_render: bool = True) -> None:
        os.environ.setdefault("LP_NUM_THREADS", SOFTWARE_RENDER_THREADS)  # read when the first GL context is made
        self.sim = SimRig(task, camera=False)
        self.sim.reset(seed)
        self.lock = threading.Lock()
        self.camera = None
        if camera:
            self.camera = SnapshotCamera(self, width=width, height=height, quality=not fast_render,
                                         rate_hz=camera_hz)
            self.camera.start()
        self.rig: Rig = dataclasses.replace(self.sim.rig, camera=self.camera, camera_inline=False,
                                            advance=self.advance, clock=None)
        self.steps = 0
        self.between_steps: Callable[[], None] | None = None

    @property
    def model(self) -> Any:
        return self.sim.world.model

    @property
    def data(self) -> Any:
        return self.sim.world.data

    @property
    def task(self) -> object | None:
        return self.sim.task

    def advance(self, dt: float) -> None:
        """Step the physics by ``dt`` s (whole physics steps, at least one; the session loop calls this every tick).

        Each physics step holds the lock on its own; between two steps
        :attr:`between_steps`, when set, runs outside it (the live session maps a glove
        sample that came in meanwhile, so it does not wait for the whole advance).
        """
        timestep = float(self.model.opt.timestep)
        n = max(1, round(dt / timestep))
        for i in range(n):
            with self.lock:
                self.sim.advance(timestep)
            if i + 1 < n and self.between_steps is not None:
                self.between_steps()
        self.steps += 1

    def copy_state(self, data: Any) -> None:
        """Copy the simulation's state into another ``MjData`` of the same model (under the lock)."""
        src = self.data
        with self.lock:
            data.time = src.time
            data.qpos[:] = src.qpos
            data.qvel[:] = src.qvel
            data.act[:] = src.act
            data.ctrl[:] = src.ctrl
            data.mocap_pos[:] = src.mocap_pos
            data.mocap_quat[:] = src.mocap_quat

    def body_poses(self) -> tuple[FloatArray, FloatArray]:
        """(nbody, 3) m positions and (nbody, 4) wxyz orientations of every body in the world, now."""
        with self.lock:
            return self.data.xpos.copy(), self.data.xquat.copy()

    def close(self) -> None:
        if self.camera is not None:
            self.camera.close()


class SnapshotCamera:
    """:class:`~typetele.devices.robot.Camera` rendering snapshots of a :class:`LiveSim` on its own thread.

    The thread owns the GL context: it renders at ``rate_hz`` (or as fast as it can),
    each frame from a copy of the state taken under the simulation's lock, and
    :meth:`read` hands out the newest frame without waiting (``None`` before the
    first, which takes a second or so: the context and the simplified meshes are
    built then). A render that raises ends the thread; :meth:`read` then raises it.
    """

    def __init__(self, live: LiveSim, *, width: int = 640, height: int = 480, quality: bool = False,
                 rate_hz: float = 15.0, clock: Any = time.perf_counter) -> None:
        from typetele.sim.camera import l515_intrinsics

        self.live, self.width, self.height, self.quality, self.clock = live, width, height, quality, clock
        self.period = 1.0 / rate_hz
        self._intrinsics = l515_intrinsics(width, height)
        self._frame: RGBDFrame | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None
        self.frames = 0

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self._intrinsics

    def start(self) -> None:
        """Start rendering (idempotent)."""
        if self._thread is None:
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name="sim-camera", daemon=True)
            self._thread.start()

    def read(self) -> RGBDFrame | None:  # type: ignore[override]
        """The newest frame (``None`` before the first); raises what stopped the render thread."""
        if self.error is not None:
            raise TypeteleError(f"the simulated camera stopped: {self.error}")
        return self._frame

    def _run(self) -> None:
        import mujoco

        from typetele.sim.camera import SimCamera

        model = self.live.model
        data = mujoco.MjData(model)
        camera = None
        try:
            self.live.copy_state(data)
            mujoco.mj_forward(model, data)
            camera = SimCamera(model, data, width=self.width, height=self.height, clock=self.clock,
                               quality=self.quality)
            deadline = time.perf_counter()
            while not self._stop.is_set():
                self.live.copy_state(data)
                mujoco.mj_kinematics(model, data)
                mujoco.mj_comPos(model, data)
                mujoco.mj_camlight(model, data)
                self._frame = camera.read()
                self.frames += 1
                deadline = max(deadline + self.period, time.perf_counter())
                self._stop.wait(deadline - time.perf_counter())
        except Exception as exc:  # reported by read(); the session marks the camera dead
            self.error = exc
        finally:
            if camera is not None:
                with contextlib.suppress(Exception):
                    camera.close()

    def close(self, timeout_s: float = 2.0) -> None:
        """Stop the render thread and free its GL context."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
            self._thread = None
