"""The operator console: a viser page in the browser, served on the loopback behind a token gate.

It shows, live: both arms and hands with their meshes posed from the simulation, the
camera's point cloud, the plan with the current step, the type of each hand with its
stretch | contract pictures, a type switch per hand ranked for the current step,
per-finger ratio bars, device health, recording state, a command box, the event log,
and an e-stop. Buttons and the command box go into the session's one command queue
(the e-stop engages at once, on the thread that reads the page's actions).

Processes and threads: the page itself (viser, the gate, the meshes, the point cloud)
lives in a child interpreter (:mod:`typetele.viewer.console_page`), so that
serialising and serving it never holds this process's interpreter lock while the
control loop waits. Here, the console's update thread takes copies of the session's
state under short locks at ``update_hz`` (the robot at ``pose_hz``, the point cloud at
``cloud_hz``; twice a second while no page is open) and sends only what changed; a
reader thread takes the page's actions. Type ranking and pictures run in the live
session's helper process. :meth:`OperatorConsole.stop` ends them all.
"""

from __future__ import annotations

import queue
import threading
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.errors import TypeteleError
from typetele.teleop.commands import Command
from typetele.viewer.console_page import MESH_RESOLUTION, SIDES, SWITCH_BUTTONS, colored_cloud, subsampled
from typetele.viewer.gate import new_token

__all__ = ["ConsoleError", "OperatorConsole", "colored_cloud", "health_markdown", "plan_markdown",
           "recording_markdown", "subsampled"]

EVENT_LINES = 12
IDLE_PERIOD_S = 0.5  # refresh period while no page is open
POSE_TOLERANCE = 1e-3  # m and quaternion components: a body that moved less is not sent again
START_TIMEOUT_S = 120.0  # the page's process: imports, meshes of both robots, the server


class ConsoleError(TypeteleError):
    """The console's page process failed to start, or ended."""


# ---------------------------------------------------------------------- text of the panels
def plan_markdown(plan: Any, index: int) -> str:
    """The plan's steps, the current one marked and bold."""
    lines = [f"**{plan.command}**", ""]
    for i, step in enumerate(plan.steps):
        hands = f"left `{step.left or '-'}`, right `{step.right or '-'}`"
        text = f"{i + 1}. {step.description}: {hands}"
        lines.append(f"**&#9654; {text}**" if i == index else f"&nbsp;&nbsp;&nbsp;{text}")
    return "  \n".join(lines)


def health_markdown(health: Sequence[Any], rates: dict[str, float]) -> str:
    """One line per device: state, sample rate, age of the newest sample."""
    lines = []
    for h in health:
        age = "-" if h.age_s is None else f"{1e3 * h.age_s:.0f} ms"
        mark = {"ok": "&#9679;", "waiting": "&#9675;"}.get(h.state, "&#9888;")
        error = f" ({h.error})" if h.error else ""
        lines.append(f"{mark} **{h.name}** {h.state}{error}: {rates.get(h.name, 0.0):.0f} Hz, age {age}")
    return "  \n".join(lines) or "no devices"


def recording_markdown(recording: bool, episodes: int, since_s: float | None, can_record: bool) -> str:
    if not can_record:
        return "recording off (start the session with `--record DIR`)"
    if recording:
        return f"&#128308; **recording** for {since_s or 0.0:.1f} s; {episodes} episode(s) saved"
    return f"idle; {episodes} episode(s) saved this session"


class OperatorConsole:
    """The browser console of a :class:`~typetele.teleop.live.LiveSession` (see the module docstring).

    Args:
        session: the live session to show and command.
        live: its :class:`~typetele.teleop.live_sim.LiveSim` (meshes and poses), or ``None`` (no 3D robot).
        library: the type library.
        host, port: where the gate listens (loopback; 0 picks a free port).
        token: the session's token (default: a fresh one); the printed URL carries it.
        update_hz: refresh rate of the panels (ratios, status), Hz.
        pose_hz: refresh rate of the robot's body poses, Hz (each moved body is one message).
        cloud_hz: point-cloud refresh rate, Hz.
        helper: a running :class:`~typetele.teleop.helper_process.HelperProcess` that ranks types by the
            embedding and renders the pictures (without one: ranking by category, pictures rendered here).
        thumbnails: show stretch | contract pictures of the current types.
        mesh_resolution: grid of the mesh simplification, m.
    """

    def __init__(self, session: Any, live: Any, library: Any, *, host: str = "127.0.0.1", port: int = 8080,
                 token: str | None = None, update_hz: float = 30.0, pose_hz: float = 10.0, cloud_hz: float = 4.0,
                 helper: Any = None, thumbnails: bool = True, mesh_resolution: float = MESH_RESOLUTION) -> None:
        from typetele.viewer.thumbnails import Thumbnails

        self.session, self.live, self.library = session, live, library
        self.host, self.token = host, token or new_token()
        self.port = port  # the gate's port once started (``port`` 0 picks one)
        self.update_period = 1.0 / update_hz
        self.pose_period = 1.0 / pose_hz
        self.cloud_period = 1.0 / cloud_hz
        self.helper = helper
        self.thumbnails = None
        if thumbnails:
            self.thumbnails = Thumbnails(library, render=helper.thumbnail if helper is not None else None)
        self.mesh_resolution = mesh_resolution
        self.sides = tuple(side for side in SIDES if side in session.mappers)
        self._url: str | None = None
        self._process: Any = None
        self._send_conn: Any = None
        self._recv_conn: Any = None
        self._send_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._reader: threading.Thread | None = None
        self._rank_thread: threading.Thread | None = None
        self._answers: queue.Queue[tuple[str, Any]] = queue.Queue()
        self.update_times: deque[float] = deque(maxlen=100_000)
        self.update_cost_s: deque[float] = deque(maxlen=100_000)  # wall time of each update here, s
        self.update_cpu_s: deque[float] = deque(maxlen=100_000)  # CPU time of the update thread per update, s
        self.clients = 0
        self._shown: dict[str, Any] = {}
        self._ranked: dict[str, list[str]] = {}
        self._rank_key: tuple[Any, ...] | None = None
        self.ranking_final = threading.Event()  # set once the current step's ranking is the embedding's
        self._sent_poses: npt.NDArray[np.float64] | None = None  # (nbody, 7) pos + wxyz as last sent
        self._rates: dict[str, tuple[float, int]] = {}
        self.error: BaseException | None = None

    # ------------------------------------------------------------------ lifecycle
    @property
    def url(self) -> str:
        """The link to open (loopback address, gate port, token)."""
        assert self._url is not None, "start() the console first"
        return self._url

    def start(self) -> None:
        """Start the page's process, wait until it serves, then start updating it.

        Raises:
            ConsoleError: the page's process failed to start (its reason), or took over ``START_TIMEOUT_S``.
        """
        from typetele.core.child_process import spawn_child

        self._process, self._send_conn, self._recv_conn = spawn_child("typetele.viewer.console_page")
        settings = {"host": self.host, "port": self.port, "token": self.token, "sides": self.sides,
                    "type_ids": tuple(self.library.ids), "mesh_resolution": self.mesh_resolution,
                    "model": self.live.model if self.live is not None else None}
        try:
            self._post(("init", settings))
            if not self._recv_conn.poll(START_TIMEOUT_S):
                raise ConsoleError(f"the console's page did not start within {START_TIMEOUT_S:.0f} s")
            kind, answer = self._recv_conn.recv()
            if kind != "ready":
                raise ConsoleError(f"the console's page failed to start: {answer}")
        except (EOFError, OSError) as exc:
            self.stop()
            raise ConsoleError(f"the console's page process ended while starting ({type(exc).__name__})") from None
        except BaseException:
            self.stop()
            raise
        self.port, self._url = answer["port"], answer["url"]
        if self.thumbnails is not None:
            self.thumbnails.start()
        self._stop.clear()
        self._reader = threading.Thread(target=self._read, name="console-actions", daemon=True)
        self._reader.start()
        self._thread = threading.Thread(target=self._run, name="console-update", daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 3.0) -> None:
        """Stop updating, then the page's process and the thumbnail worker (each joined with a timeout)."""
        from typetele.core.child_process import end_child

        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
            self._thread = None
        process, self._process = self._process, None
        if process is not None:
            if not self._post(None, timeout_s=1.0):
                process.terminate()  # it stopped reading: the update thread is stuck in a send
            end_child(process, timeout_s)
            self._send_conn.close()
            if self._reader is not None:
                self._reader.join(timeout_s)
            self._recv_conn.close()
        if self.thumbnails is not None:
            self.thumbnails.stop()

    def update_rate_hz(self) -> float:
        """Page updates per second over the console's life so far."""
        times = self.update_times
        if len(times) < 2 or times[-1] <= times[0]:
            return 0.0
        return (len(times) - 1) / (times[-1] - times[0])

    def page(self, timeout_s: float = 10.0) -> dict[str, Any]:
        """What the page shows now: the keys of :mod:`typetele.viewer.console_page`'s changes as shown, the
        point cloud's ``cloud_points``, ``cloud_top_z`` (m) and ``cloud_finite``, the robot's ``robot_bodies``
        (body frames with meshes) and ``poses_shown`` (body poses applied so far), and ``clients``."""
        while not self._answers.empty():
            self._answers.get_nowait()
        self._post(("query", None))
        try:
            return self._answers.get(timeout=timeout_s)[1]
        except queue.Empty:
            raise ConsoleError(f"the console's page did not answer within {timeout_s:.0f} s") from None

    def _post(self, message: Any, timeout_s: float = -1.0) -> bool:
        """Send one message to the page's process; ``False`` when it is gone (or, with ``timeout_s``, when
        another send has been stuck that long: a page process that stopped reading)."""
        if not self._send_lock.acquire(timeout=timeout_s):
            return False
        try:
            self._send_conn.send(message)
            return True
        except (OSError, ValueError):
            return False
        finally:
            self._send_lock.release()

    def _fail(self, text: str) -> None:
        if self.error is None:
            self.error = ConsoleError(text)
            self.session.notice("console", f"console updates stopped: {text}")

    def _read(self) -> None:
        """The page's messages: actions, the count of open pages, answers to :meth:`page`."""
        actions = {"switch": self.switch, "say": self.say, "estop": self.estop, "end": self.end_session}
        while True:
            try:
                kind, payload = self._recv_conn.recv()
            except (EOFError, OSError, ValueError):
                if not self._stop.is_set():
                    self._fail("the console's page process ended")
                return
            if kind == "action":
                action, args = payload
                try:
                    actions[action](*args)
                except (KeyError, TypeError, TypeteleError) as exc:
                    self.session.notice("rejected", f"console {action} {args!r}: {exc}")
            elif kind == "clients":
                self.clients = int(payload)
            elif kind == "state":
                self._answers.put((kind, payload))
            elif kind == "failed":
                self._fail(f"the console's page failed: {payload}")

    # ------------------------------------------------------------------ actions (any thread)
    def switch(self, side: str, type_id: str) -> None:
        """Put ``side`` on ``type_id`` through the command queue (a bimanual type takes both hands)."""
        kind = self.library.get(type_id)
        hand = "both" if kind.bimanual else side
        self.session.commands.push(Command(kind="switch", text=f"switch {hand} to {kind.name}", source="console",
                                           side=hand, type_id=type_id))

    def say(self, text: str) -> None:
        """Queue ``text`` exactly as if it had been said; a text that is not understood is reported in the log."""
        text = text.strip()
        if not text:
            return
        if self.session.commands.push_text(text, source="console") is None:
            reason = self.session.commands.rejected[-1].reason
            self.session.notice("rejected", f"console {text!r}: {reason}")

    def estop(self) -> None:
        """Engage the emergency stop now."""
        self.session.engage_estop("console e-stop button")

    def end_session(self) -> None:
        self.session.request_end("console: End session")

    # ------------------------------------------------------------------ updating
    def _run(self) -> None:
        next_cloud = next_slow = next_pose = 0.0
        deadline = time.perf_counter()
        while not self._stop.is_set():
            start = time.perf_counter()
            cpu_start = time.thread_time()
            watched = self.clients > 0  # without a page open, refresh slowly: the state stays current, cheaply
            period = self.update_period if watched else IDLE_PERIOD_S
            changes: dict[str, Any] = {}
            try:
                if start >= next_pose:
                    next_pose = start + (self.pose_period if watched else IDLE_PERIOD_S)
                    changes["poses"] = self._moved_bodies()
                self._fast_panels(changes)
                if start >= next_slow:
                    next_slow = start + 0.2
                    self._slow_panels(changes)
                if start >= next_cloud:
                    next_cloud = start + (self.cloud_period if watched else IDLE_PERIOD_S)
                    self._new_cloud(changes)
            except Exception as exc:  # the page stops refreshing; the session is told once and goes on
                self._fail(f"{type(exc).__name__}: {exc}")
                return
            if not changes.get("poses"):
                changes.pop("poses", None)
            if changes and not self._post(("update", changes)):
                if not self._stop.is_set():
                    self._fail("the console's page process ended")
                return
            self.update_times.append(start)
            self.update_cost_s.append(time.perf_counter() - start)
            self.update_cpu_s.append(time.thread_time() - cpu_start)
            deadline += period
            now = time.perf_counter()
            if now - deadline > period:
                deadline = now
            self._stop.wait(max(0.0, min(deadline - now, period)))

    def _moved_bodies(self) -> dict[int, tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]]:
        """Bodies that moved more than :data:`POSE_TOLERANCE` since last sent: {id: (pos (3,), wxyz (4,))}."""
        if self.live is None:
            return {}
        pos, quat = self.live.body_poses()
        poses = np.concatenate([pos, quat], axis=1)
        sent = self._sent_poses
        moved = (np.arange(len(poses)) if sent is None
                 else np.flatnonzero(np.abs(poses - sent).max(axis=1) > POSE_TOLERANCE))
        if sent is None:
            self._sent_poses = poses
        else:
            sent[moved] = poses[moved]
        return {int(body): (pos[body], quat[body]) for body in moved}

    def _set(self, changes: dict[str, Any], key: str, value: Any) -> None:
        """Put ``value`` in ``changes`` only when it differs from what was sent last."""
        if self._shown.get(key) != value:
            self._shown[key] = value
            changes[key] = value

    def _fast_panels(self, changes: dict[str, Any]) -> None:
        sample = self.session.hand_device.slot.get()
        for side in self.sides:
            if sample is None or not sample.value.valid[SIDES.index(side)]:
                continue
            ratios = self.session.mappers[side].ratios(sample.value.tips)[SIDES.index(side)]
            if np.all(np.isfinite(ratios)):
                self._set(changes, f"{side}.ratios", [round(float(v), 2) for v in ratios])

    def _slow_panels(self, changes: dict[str, Any]) -> None:
        session = self.session
        runner = session.plan_runner
        now = session.clock()
        estop = "**ENGAGED**" if session.estop.engaged else "off"
        loop_hz = _rate(session.tick_start)
        self._set(changes, "status", f"**TypeTele** session: loop {loop_hz:.0f} Hz, console "
                                     f"{self.update_rate_hz():.0f} Hz, e-stop {estop}")
        self._set(changes, "plan", plan_markdown(runner.plan, runner.index))
        key = (id(runner.plan), runner.index)
        if key != self._rank_key and (self._rank_thread is None or not self._rank_thread.is_alive()):
            self._rank_key = key
            self._rank_thread = threading.Thread(target=self._rank, args=(runner.plan, runner.index),
                                                 name="console-rank", daemon=True)
            self._rank_thread.start()
        for side in self.sides:
            type_id = runner.type_for(side)
            name = self.library.get(type_id).name if type_id else "none"
            self._set(changes, f"{side}.type", f"type: **{name}** (`{type_id or '-'}`)")
            if type_id and self.thumbnails is not None:
                image = self.thumbnails.get(type_id, side)
                if image is not None and self._shown.get(f"{side}.image") != type_id:
                    self._shown[f"{side}.image"] = type_id
                    changes[f"{side}.image"] = image
            ranked = [t for t in self._ranked.get(side, []) if t != type_id][:SWITCH_BUTTONS]
            self._set(changes, f"{side}.buttons", ranked + ["-"] * (SWITCH_BUTTONS - len(ranked)))
        health = session.health()
        rates = {h.name: self._rate_of(h.name, h.samples, now) for h in health}
        self._set(changes, "health", health_markdown(health, rates))
        since = now - session._episode_start if session.recording else None
        self._set(changes, "recording", recording_markdown(session.recording, session.episodes_recorded, since,
                                                           session.recorder is not None))
        events = session.events[-EVENT_LINES:]
        start = session.events[0].time if session.events else now
        text = "  \n".join(f"`{e.time - start:6.1f}` {e.kind}: {e.message}" for e in reversed(events))
        self._set(changes, "events", text or "no events yet")

    def _rate_of(self, name: str, samples: int, now: float) -> float:
        """Samples per second of a device over the last second or so."""
        last = self._rates.get(name)
        if last is None or now - last[0] > 1.0:
            self._rates[name] = (now, samples)
            if last is not None:
                self._shown[f"rate.{name}"] = (samples - last[1]) / (now - last[0])
        return float(self._shown.get(f"rate.{name}", 0.0))

    def _rank(self, plan: Any, index: int) -> None:
        """Rank at once by category, then by the helper's embedding (its first ranking loads the model)."""
        from typetele.viewer.ranking import TypeRanker

        self.ranking_final.clear()
        step = plan.steps[index]
        quick = TypeRanker(self.library, index=False)
        self._ranked = {side: quick.rank(step.description, step.type_for(side), limit=SWITCH_BUTTONS + 1)
                        for side in self.sides}
        if self.helper is not None:
            try:
                self._ranked = {side: self.helper.rank(step.description, step.type_for(side), SWITCH_BUTTONS + 1)
                                for side in self.sides}
            except TypeteleError as exc:
                self.session.notice("console", f"types ranked by category only: {exc}")
        self.ranking_final.set()

    def _new_cloud(self, changes: dict[str, Any]) -> None:
        """The camera's newest frame, subsampled, when there is one not sent yet (the page makes its points)."""
        device = self.session.camera_device
        if device is None or self.live is None:
            return
        sample = device.slot.get()
        if sample is None or self._shown.get("cloud") == sample.seq:
            return
        self._shown["cloud"] = sample.seq
        changes["cloud"] = subsampled(sample.value)


def _rate(starts: Sequence[float], window: int = 100) -> float:
    """Ticks per second over the last ``window`` tick starts."""
    n = len(starts)
    if n < 2:
        return 0.0
    first = starts[max(0, n - window)]
    last = starts[n - 1]
    return (min(window, n) - 1) / (last - first) if last > first else 0.0
