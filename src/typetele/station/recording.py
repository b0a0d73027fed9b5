"""Recording beside the robot, driven from the operator's machine.

:class:`StationRecorder` runs on the robot station: a :class:`~typetele.record.Recorder`
samples the station's own camera frames and robot state at the recording rate, and
the operator's commanded actions and types, which arrive as ``annotate`` messages. The
frames never cross the link. :class:`RemoteRecorder` is what the operator's
:class:`~typetele.teleop.session.Session` holds instead of a recorder (it has the
same episode methods): it opens and closes episodes at the station and, while one is
open, sends the session's action and types at ``annotate_hz``.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.devices.robot import RGBDFrame
from typetele.errors import TypeteleError

F32Array = npt.NDArray[np.float32]
DATASET_NAME = "dataset.zarr"
MAX_TYPE_ID_CHARS = 80


class StationRecorder:
    """The station's recorder: its camera and state, the operator's action and types.

    Args:
        folder: where ``dataset.zarr`` is (created, or appended to).
        camera: the newest camera frame (``None`` before the first).
        state: the measured state now, (44,) float32 (:func:`typetele.record.frame.pack_state`).
        rgb_shape: (H, W) of the camera.
        fps: frames per second.
        metadata: extra attributes of a new store.
    """

    def __init__(self, folder: Path, *, camera: Callable[[], RGBDFrame | None], state: Callable[[], F32Array],
                 rgb_shape: tuple[int, int], fps: float = 15.0, metadata: dict[str, Any] | None = None) -> None:
        from typetele.record import EpisodeWriter, FrameSources, Recorder, RecorderConfig

        config = RecorderConfig(fps=fps)
        Path(folder).mkdir(parents=True, exist_ok=True)
        self.writer = EpisodeWriter(Path(folder) / DATASET_NAME, fps=fps, num_points=config.sampler.num_points,
                                    rgb_shape=rgb_shape, metadata={"source": "typetele robot-station",
                                                                   **(metadata or {})})
        self._camera, self._state = camera, state
        self._action: F32Array | None = None
        self._types: tuple[str | None, str | None] = (None, None)
        self._lock = threading.Lock()  # one episode command at a time (the link and the watchdog both end episodes)
        self.recorder = Recorder(self.writer, FrameSources(camera=self._frame, state=state, action=self._action_now,
                                                           types=lambda: self._types), config)
        self.recorder.start()

    def _frame(self) -> RGBDFrame:
        frame = self._camera()
        if frame is None:
            raise TypeteleError("no camera frame yet")
        return frame

    def _action_now(self) -> F32Array:
        action = self._action
        return self._state() if action is None else action  # measured where nothing was commanded yet

    def annotate(self, action: npt.ArrayLike, types: list[Any]) -> None:
        """The operator's commanded targets (44,) and (left, right) type ids (``None``: no type)."""
        if len(types) != 2 or not all(t is None or (isinstance(t, str) and 0 < len(t) <= MAX_TYPE_ID_CHARS)
                                      for t in types):
            raise TypeteleError(f"annotate: types must be [left, right], each a type id of at most "
                                f"{MAX_TYPE_ID_CHARS} characters or null, got {str(types)[:80]}")
        self._action = np.array(action, dtype=np.float32).reshape(-1)
        self._types = (types[0], types[1])

    def command(self, action: str) -> dict[str, Any]:
        """``start``, ``stop`` (commit), ``discard`` or ``status``; the status after it, with ``episode``."""
        with self._lock:
            return self._command(action)

    def _command(self, action: str) -> dict[str, Any]:
        result: dict[str, Any] = {}
        if action == "start":
            if not self.writer.in_episode:
                self._action, self._types = None, (None, None)
                self.recorder.start_episode()
        elif action == "stop":
            result["episode"] = self.recorder.end_episode() if self.writer.in_episode else None
        elif action == "discard":
            result["discarded_frames"] = self.recorder.discard_episode() if self.writer.in_episode else 0
        elif action != "status":
            raise TypeteleError(f"record: unknown action {action!r}; valid: start, stop, discard, status")
        return {**self.status(), **result}

    def status(self) -> dict[str, Any]:
        s = self.recorder.status()
        return {"recording": s.recording, "episode_frames": s.episode_frames, "episodes": s.episodes,
                "missed": s.missed, "errors": s.errors, "last_error": s.last_error}

    def close(self) -> int | None:
        """Commit the open episode (nothing recorded is lost) and end the recorder's thread; its index."""
        with self._lock:
            index = self.recorder.end_episode() if self.writer.in_episode else None
            self.recorder.stop()
        return index


class RemoteRecorder:
    """A session's recorder whose frames are taken at the robot station (see the module docstring).

    Args:
        robot: the link (:class:`~typetele.station.remote_robot.RemoteRobot`).
        sources: the session's :class:`~typetele.record.FrameSources`; only ``action`` and ``types`` are read.
        annotate_hz: how often the action and types are sent while recording, Hz.
    """

    def __init__(self, robot: Any, sources: Any, *, annotate_hz: float = 30.0) -> None:
        self.robot, self.sources = robot, sources
        self.period = 1.0 / annotate_hz
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.annotate_errors = 0

    def _record(self, action: str) -> dict[str, Any]:
        return self.robot.request("record", {"action": action})

    def start_episode(self) -> None:
        self._record("start")
        self._stop.clear()
        self._thread = threading.Thread(target=self._annotate, name="remote-recorder", daemon=True)
        self._thread.start()

    def _annotate(self) -> None:
        while not self._stop.wait(self.period):
            try:
                types = self.sources.types()
                action = np.asarray(self.sources.action(), dtype=np.float32)
                self.robot.send("annotate", {"types": list(types)}, {"action": action})
            except Exception:  # a source failing costs one annotation, never the recording
                self.annotate_errors += 1

    def _end_annotating(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
            self._thread = None

    def end_episode(self) -> int | None:
        """Commit the episode at the station; its index (``None`` if it had no frames)."""
        self._end_annotating()
        return self._record("stop")["episode"]

    def discard_episode(self) -> int:
        self._end_annotating()
        return int(self._record("discard")["discarded_frames"])

    def status(self) -> Any:
        from typetele.record import RecorderStatus

        s = self._record("status")
        return RecorderStatus(s["recording"], s["episode_frames"], s["episodes"], s["missed"], s["errors"],
                              s["last_error"])
