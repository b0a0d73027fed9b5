"""Recorders: sample the robot's camera, proprioception, action and types at a fixed rate into a writer.

Two clocks, one capture: :class:`Recorder` owns a thread that ticks on a wall (or
injected) clock; :class:`SimTimeRecorder` has no thread and records from the
simulation loop whenever the simulated clock passes the next frame time (so its
rate holds in simulated time, and rendering stays on the thread that owns the GL
context).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from typetele.record.errors import FrameError
from typetele.record.frame import RecordFrame
from typetele.record.pointcloud import PointCloudSampler
from typetele.record.writer import EpisodeWriter


class CameraFrame(Protocol):
    """What a camera source returns (:class:`typetele.devices.robot.RGBDFrame` is one)."""

    rgb: npt.NDArray[np.uint8]

    def point_cloud(self, *, frame: str = "world", stride: int = 1) -> npt.NDArray[np.float32]: ...


@dataclass(frozen=True, kw_only=True)
class FrameSources:
    """Callables the recorders sample; each returns the value *now*.

    Attributes:
        camera: an RGB-D frame (its ``point_cloud(frame="world")`` is cropped and sampled).
        state: (44,) measured proprioception (see :func:`typetele.record.frame.pack_state`).
        action: (44,) the commanded targets, same layout.
        types: (left, right) current type ids, ``None`` for no type.
    """

    camera: Callable[[], CameraFrame]
    state: Callable[[], npt.ArrayLike]
    action: Callable[[], npt.ArrayLike]
    types: Callable[[], tuple[str | None, str | None]]


@dataclass(frozen=True, kw_only=True)
class RecorderConfig:
    """Rate and point-cloud settings.

    Attributes:
        fps: frames per second (>= 1).
        sampler: crop, voxel size (m), points per cloud and seed.
        record_rgb: store the camera's RGB with each frame.
        depth_stride: take every n-th depth pixel in each direction before cropping.
    """

    fps: float = 15.0
    sampler: PointCloudSampler = field(default_factory=PointCloudSampler)
    record_rgb: bool = True
    depth_stride: int = 1

    def __post_init__(self) -> None:
        if not self.fps >= 1.0:
            raise FrameError(f"recorder fps must be >= 1, got {self.fps!r}")
        if self.depth_stride < 1:
            raise FrameError(f"depth_stride must be >= 1, got {self.depth_stride}")


def capture_frame(sources: FrameSources, config: RecorderConfig, timestamp: float) -> RecordFrame:
    """One :class:`RecordFrame` from the sources, stamped ``timestamp`` s."""
    image = sources.camera()
    points = config.sampler(image.point_cloud(frame="world", stride=config.depth_stride))
    left, right = sources.types()
    return RecordFrame(
        point_cloud=points,
        state=np.asarray(sources.state(), dtype=np.float32),
        action=np.asarray(sources.action(), dtype=np.float32),
        types=(left, right),
        timestamp=float(timestamp),
        rgb=np.ascontiguousarray(image.rgb) if config.record_rgb else None,
    )


@dataclass(frozen=True)
class RecorderStatus:
    """Health of a recorder.

    Attributes:
        recording: an episode is open.
        episode_frames: frames of the open episode.
        episodes: committed episodes in the store.
        missed: frame times that passed without a frame (the loop ran late).
        errors: frames lost to a source or writer error; ``last_error`` says the newest.
    """

    recording: bool
    episode_frames: int
    episodes: int
    missed: int
    errors: int
    last_error: str | None


class _EpisodeControl:
    """Episode start/end/discard and status, guarded by one lock shared with the capture path."""

    def __init__(self, writer: EpisodeWriter, sources: FrameSources, config: RecorderConfig) -> None:
        if abs(writer.fps - config.fps) > 1e-9:
            raise FrameError(f"recorder runs at {config.fps} fps but the dataset {writer.path} is {writer.fps} fps")
        if config.sampler.num_points != writer.num_points:
            raise FrameError(f"recorder samples {config.sampler.num_points} points per cloud but the dataset "
                             f"{writer.path} holds {writer.num_points}")
        if config.record_rgb != (writer.rgb_shape is not None):
            raise FrameError(f"recorder {'records' if config.record_rgb else 'does not record'} RGB but the "
                             f"dataset {writer.path} {'has no' if writer.rgb_shape is None else 'holds'} RGB images")
        self.writer, self.sources, self.config = writer, sources, config
        self.period = 1.0 / config.fps
        self._lock = threading.Lock()
        self.missed = 0
        self.errors = 0
        self.last_error: str | None = None

    def start_episode(self) -> None:
        with self._lock:
            self.writer.start_episode()
            self._on_episode_start()

    def end_episode(self) -> int | None:
        """Commit the open episode; its index, or ``None`` when it had no frames."""
        with self._lock:
            return self.writer.end_episode()

    def discard_episode(self) -> int:
        """Drop the open episode; returns how many frames it had."""
        with self._lock:
            return self.writer.discard_episode()

    def status(self) -> RecorderStatus:
        with self._lock:
            return RecorderStatus(self.writer.in_episode, self.writer.episode_frames, self.writer.num_episodes,
                                  self.missed, self.errors, self.last_error)

    def _on_episode_start(self) -> None:
        """Hook: reset the frame schedule."""

    def _record(self, timestamp: float) -> bool:
        """Capture and write one frame if an episode is open (caller holds the lock)."""
        if not self.writer.in_episode:
            return False
        try:
            self.writer.add_frame(capture_frame(self.sources, self.config, timestamp))
        except Exception as exc:  # a source failing must not kill the recording; it is counted and kept
            self.errors += 1
            self.last_error = f"{type(exc).__name__}: {exc}"
            return False
        return True


class Recorder(_EpisodeControl):
    """Records at ``config.fps`` on its own thread, while an episode is open.

    Args:
        writer: where the frames go (only this recorder's thread writes frames).
        sources: the callables to sample (they must be safe to call from that thread).
        clock: monotonic seconds; injectable with ``sleep`` for tests.
    """

    def __init__(
        self,
        writer: EpisodeWriter,
        sources: FrameSources,
        config: RecorderConfig | None = None,
        *,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        super().__init__(writer, sources, config or RecorderConfig())
        self.clock, self.sleep = clock, sleep
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._next: float | None = None

    def start(self) -> None:
        if self._thread is not None:
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="typetele-recorder", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        """End the thread (an open episode stays open: end or discard it)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    def _on_episode_start(self) -> None:
        self._next = None

    def _run(self) -> None:
        while not self._stop.is_set():
            now = self.clock()
            with self._lock:
                if self.writer.in_episode:
                    if self._next is None:
                        self._next = now
                    if now >= self._next:
                        self._record(now)
                        late = int((now - self._next) // self.period)
                        self.missed += late
                        self._next += (late + 1) * self.period
                    wait = self._next - now
                else:
                    wait = self.period
            self.sleep(max(0.0, min(wait, self.period)))


class SimTimeRecorder(_EpisodeControl):
    """Records from the simulation loop: call :meth:`poll` with the simulated time after each step.

    The first poll of an episode records a frame at once; later ones record when
    ``sim_time`` reaches the next multiple of the period after it. A step that jumps
    over several frame times records one frame and counts the rest as ``missed``.
    """

    def __init__(self, writer: EpisodeWriter, sources: FrameSources, config: RecorderConfig | None = None) -> None:
        super().__init__(writer, sources, config or RecorderConfig())
        self._t0: float | None = None
        self._k = 0

    def _on_episode_start(self) -> None:
        self._t0, self._k = None, 0

    def poll(self, sim_time: float) -> bool:
        """Record a frame if ``sim_time`` (s) has passed the next frame time; True when one was recorded."""
        with self._lock:
            if not self.writer.in_episode:
                return False
            if self._t0 is None:
                self._t0 = sim_time
            due = self._t0 + self._k * self.period
            if sim_time + 1e-9 < due:
                return False
            passed = int(np.floor((sim_time - self._t0) / self.period + 1e-9))
            self.missed += passed - self._k
            self._k = passed + 1
            return self._record(sim_time)
