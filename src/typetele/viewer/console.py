"""The operator console: a viser page in the browser, served on the loopback behind a token gate.

It shows, live: both arms and hands with their meshes posed from the simulation, the
camera's point cloud, the plan with the current step, the type of each hand with its
stretch | contract pictures, a type switch per hand ranked for the current step,
per-finger ratio bars, device health, recording state, a command box, the event log,
and an e-stop. Buttons and the command box go into the session's one command queue
(the e-stop engages at once, from the console's thread).

Threads: viser serves on its own thread (and runs callbacks on its pool); the
console's update thread refreshes the page at ``update_hz`` (the point cloud at
``cloud_hz``) from copies taken under short locks, so the session loop never waits
for it; thumbnails render on a worker of their own. :meth:`OperatorConsole.stop`
ends them all.
"""

from __future__ import annotations

import contextlib
import io
import threading
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.errors import TypeteleError
from typetele.robots.fingers import FINGERS
from typetele.teleop.commands import Command
from typetele.viewer.gate import TokenGate, new_token

SIDES = ("left", "right")
SWITCH_BUTTONS = 6
EVENT_LINES = 12
CLOUD_POINTS = 6000
MESH_RESOLUTION = 4e-3  # m (the camera's own fast-mode grid): both robots in about 120k triangles
POSE_TOLERANCE = 1e-3  # m and quaternion components: a body that moved less is not sent again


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


def colored_cloud(frame: Any, *, stride: int = 4, limit: int = CLOUD_POINTS,
                  rng: np.random.Generator | None = None) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint8]]:
    """(N, 3) world points and (N, 3) RGB of a camera frame, every ``stride``-th pixel, at most ``limit``."""
    points = frame.point_cloud(frame="world", stride=stride)
    valid = frame.depth[::stride, ::stride] > 0
    colors = frame.rgb[::stride, ::stride][valid]
    if len(points) > limit:
        pick = (rng or np.random.default_rng(0)).choice(len(points), limit, replace=False)
        points, colors = points[pick], colors[pick]
    return points.astype(np.float32), np.ascontiguousarray(colors, dtype=np.uint8)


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
        self.host, self.port, self.token = host, port, token or new_token()
        self.update_period = 1.0 / update_hz
        self.pose_period = 1.0 / pose_hz
        self.cloud_period = 1.0 / cloud_hz
        self.helper = helper
        self.thumbnails = None
        if thumbnails:
            self.thumbnails = Thumbnails(library, render=helper.thumbnail if helper is not None else None)
        self.mesh_resolution = mesh_resolution
        self.server: Any = None
        self.gate: TokenGate | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._rank_thread: threading.Thread | None = None
        self.update_times: deque[float] = deque(maxlen=100_000)
        self.update_cost_s: deque[float] = deque(maxlen=100_000)
        self.clients = 0
        self._shown: dict[str, Any] = {}
        self._ranked: dict[str, list[str]] = {}
        self._rank_key: tuple[Any, ...] | None = None
        self.ranking_final = threading.Event()  # set once the current step's ranking is the embedding's
        self._bodies: dict[int, Any] = {}
        self._sent_poses: dict[int, npt.NDArray[np.float64]] = {}
        self._rates: dict[str, tuple[float, int]] = {}
        self.error: BaseException | None = None

    # ------------------------------------------------------------------ lifecycle
    @property
    def url(self) -> str:
        """The link to open (loopback address, gate port, token)."""
        assert self.gate is not None, "start() the console first"
        return self.gate.url

    def start(self) -> None:
        """Serve the page (viser on a private loopback port, the gate in front) and start updating it."""
        import viser

        with contextlib.redirect_stdout(io.StringIO()):  # viser prints its own banner; the session prints the URL
            self.server = viser.ViserServer(host="127.0.0.1", port=0, label="TypeTele", verbose=False)
        try:
            self.gate = TokenGate(self.server.get_port(), token=self.token, host=self.host, port=self.port)
            self.gate.start()
            self.server.on_client_connect(self._on_connect)
            self.server.on_client_disconnect(self._on_disconnect)
            self._build_scene()
            self._build_panel()
        except BaseException:
            self.stop()
            raise
        if self.thumbnails is not None:
            self.thumbnails.start()
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="console-update", daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 3.0) -> None:
        """Stop updating, then the gate, viser and the thumbnail worker (each joined with a timeout)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
            self._thread = None
        if self.gate is not None:
            self.gate.stop()
        if self.server is not None:
            # viser's thread prints "Server stopped" when it ends; wait for it here so that the line never lands
            # on stdout after the session's last (JSON) line
            thread = getattr(getattr(self.server, "_websock_server", None), "_server_thread", None)
            with contextlib.redirect_stdout(io.StringIO()):
                self.server.stop()
                if thread is not None:
                    thread.join(timeout_s)
            self.server = None
        if self.thumbnails is not None:
            self.thumbnails.stop()

    def update_rate_hz(self) -> float:
        """Page updates per second over the console's life so far."""
        times = self.update_times
        if len(times) < 2 or times[-1] <= times[0]:
            return 0.0
        return (len(times) - 1) / (times[-1] - times[0])

    def _on_connect(self, client: Any) -> None:
        self.clients += 1

    def _on_disconnect(self, client: Any) -> None:
        self.clients -= 1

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

    # ------------------------------------------------------------------ building the page
    def _build_scene(self) -> None:
        scene = self.server.scene
        self.server.initial_camera.position = (-0.9, 0.0, 1.5)
        self.server.initial_camera.look_at = (0.45, 0.0, 0.75)
        self.server.initial_camera.up = (0.0, 0.0, 1.0)
        scene.set_up_direction("+z")
        scene.add_grid("/floor", width=3.0, height=3.0, cell_size=0.25, position=(0.4, 0.0, 0.0))
        if self.live is None:
            return
        from typetele.viewer.meshes import body_meshes

        for k, mesh in enumerate(body_meshes(self.live.model, resolution=self.mesh_resolution)):
            if mesh.body not in self._bodies:
                self._bodies[mesh.body] = scene.add_frame(f"/robot/{mesh.name}", show_axes=False)
            scene.add_mesh_simple(f"/robot/{mesh.name}/part{k}", mesh.vertices, mesh.faces, color=mesh.color,
                                  opacity=None if mesh.opacity >= 0.99 else mesh.opacity, side="double",
                                  cast_shadow=False, receive_shadow=False)
        self._pose_bodies(force=True)
        self._cloud = scene.add_point_cloud("/camera/points", np.zeros((1, 3), np.float32),
                                            np.zeros((1, 3), np.uint8), point_size=0.004, point_shape="circle")

    def _build_panel(self) -> None:
        gui = self.server.gui
        self._status = gui.add_markdown("starting")
        estop = gui.add_button("E-STOP", color="red", hint="Emergency stop: arms and hands hold now")
        estop.on_click(lambda _: self.estop())
        resume = gui.add_button("Resume", hint="Release the emergency stop")
        resume.on_click(lambda _: self.say("resume"))
        end = gui.add_button("End session", color="gray", hint="Stop the arms, close the recording, end")
        end.on_click(lambda _: self.end_session())
        with gui.add_folder("Plan"):
            self._plan = gui.add_markdown("")
            steps = gui.add_button_group("Step", ("Previous step", "Next step"))
            steps.on_click(lambda event: self.say(str(event.target.value).lower()))
        self._hands: dict[str, dict[str, Any]] = {}
        for side in SIDES:
            if side not in self.session.mappers:
                continue
            with gui.add_folder(f"{side.capitalize()} hand"):
                parts: dict[str, Any] = {"type": gui.add_markdown("")}
                parts["image"] = gui.add_image(np.full((80, 160, 3), 255, np.uint8), label="stretch | contract")
                parts["ratios"] = [gui.add_slider(f, min=0.0, max=1.0, step=0.01, initial_value=0.0, disabled=True)
                                   for f in FINGERS]
                gui.add_markdown("switch type (ranked for this step):")
                buttons = []
                for _ in range(SWITCH_BUTTONS):
                    button = gui.add_button("-")
                    button.on_click(lambda event, side=side: self._clicked(side, event.target.label))
                    buttons.append(button)
                parts["buttons"] = buttons
                every = gui.add_dropdown("any type", ("-", *self.library.ids), initial_value="-")
                every.on_update(lambda event, side=side: self._picked(side, event.target))
                parts["dropdown"] = every
                self._hands[side] = parts
        with gui.add_folder("Devices"):
            self._health = gui.add_markdown("")
        with gui.add_folder("Recording"):
            self._recording = gui.add_markdown("")
            record = gui.add_button_group("Episode", ("Start", "Stop", "Discard"))
            record.on_click(lambda event: self.say(
                {"Start": "start recording", "Stop": "stop recording", "Discard": "discard"}[event.target.value]))
        with gui.add_folder("Command"):
            self._command = gui.add_text("say", initial_value="", hint="e.g. switch right to tip pinch")
            send = gui.add_button("Send")
            send.on_click(lambda _: self._send())
        with gui.add_folder("Events"):
            self._events = gui.add_markdown("")

    def _clicked(self, side: str, label: str) -> None:
        if label in self.library:
            self.switch(side, label)

    def _picked(self, side: str, dropdown: Any) -> None:
        value = dropdown.value
        if value in self.library:
            self.switch(side, value)
            dropdown.value = "-"

    def _send(self) -> None:
        text = self._command.value
        self._command.value = ""
        self.say(text)

    # ------------------------------------------------------------------ updating
    def _run(self) -> None:
        next_cloud = next_slow = next_pose = 0.0
        deadline = time.perf_counter()
        while not self._stop.is_set():
            start = time.perf_counter()
            try:
                with self.server.atomic():
                    if start >= next_pose:
                        next_pose = start + self.pose_period
                        self._pose_bodies()
                    self._fast_panels()
                    if start >= next_slow:
                        next_slow = start + 0.2
                        self._slow_panels()
                if start >= next_cloud:
                    next_cloud = start + self.cloud_period
                    self._update_cloud()
            except Exception as exc:  # the page stops refreshing; the session is told once and goes on
                self.error = exc
                self.session.notice("console", f"console updates stopped: {type(exc).__name__}: {exc}")
                return
            self.update_times.append(start)
            self.update_cost_s.append(time.perf_counter() - start)
            deadline += self.update_period
            now = time.perf_counter()
            if now - deadline > self.update_period:
                deadline = now
            self._stop.wait(max(0.0, deadline - now))

    def _pose_bodies(self, force: bool = False) -> None:
        if self.live is None or not self._bodies:
            return
        pos, quat = self.live.body_poses()
        for body, handle in self._bodies.items():
            pose = np.concatenate([pos[body], quat[body]])
            last = self._sent_poses.get(body)
            if force or last is None or np.abs(pose - last).max() > POSE_TOLERANCE:
                handle.position = pos[body]
                handle.wxyz = quat[body]
                self._sent_poses[body] = pose

    def _set(self, key: str, handle: Any, attribute: str, value: Any) -> None:
        """Send ``value`` only when it changed (a page update is one message per changed element)."""
        if self._shown.get(key) != value:
            self._shown[key] = value
            setattr(handle, attribute, value)

    def _fast_panels(self) -> None:
        sample = self.session.hand_device.slot.get()
        for side, parts in self._hands.items():
            if sample is None or not sample.value.valid[SIDES.index(side)]:
                continue
            ratios = self.session.mappers[side].ratios(sample.value.tips)[SIDES.index(side)]
            for finger, slider, value in zip(FINGERS, parts["ratios"], ratios, strict=True):
                if np.isfinite(value):
                    self._set(f"{side}.{finger}", slider, "value", round(float(value), 2))

    def _slow_panels(self) -> None:
        session = self.session
        runner = session.plan_runner
        now = session.clock()
        estop = "**ENGAGED**" if session.estop.engaged else "off"
        loop_hz = _rate(session.tick_start)
        self._set("status", self._status, "content",
                  f"**TypeTele** session: loop {loop_hz:.0f} Hz, console {self.update_rate_hz():.0f} Hz, "
                  f"e-stop {estop}")
        self._set("plan", self._plan, "content", plan_markdown(runner.plan, runner.index))
        key = (id(runner.plan), runner.index)
        if key != self._rank_key and (self._rank_thread is None or not self._rank_thread.is_alive()):
            self._rank_key = key
            self._rank_thread = threading.Thread(target=self._rank, args=(runner.plan, runner.index),
                                                 name="console-rank", daemon=True)
            self._rank_thread.start()
        for side, parts in self._hands.items():
            type_id = runner.type_for(side)
            name = self.library.get(type_id).name if type_id else "none"
            self._set(f"{side}.type", parts["type"], "content", f"type: **{name}** (`{type_id or '-'}`)")
            if type_id and self.thumbnails is not None:
                image = self.thumbnails.get(type_id, side)
                if image is not None and self._shown.get(f"{side}.image") != type_id:
                    self._shown[f"{side}.image"] = type_id
                    parts["image"].image = image
            ranked = [t for t in self._ranked.get(side, []) if t != type_id][:SWITCH_BUTTONS]
            for k, button in enumerate(parts["buttons"]):
                label = ranked[k] if k < len(ranked) else "-"
                self._set(f"{side}.button{k}", button, "label", label)
        rates = {h.name: self._rate_of(h.name, h.samples, now) for h in session.health()}
        self._set("health", self._health, "content", health_markdown(session.health(), rates))
        since = now - session._episode_start if session.recording else None
        self._set("recording", self._recording, "content",
                  recording_markdown(session.recording, session.episodes_recorded, since,
                                     session.recorder is not None))
        events = session.events[-EVENT_LINES:]
        start = session.events[0].time if session.events else now
        text = "  \n".join(f"`{e.time - start:6.1f}` {e.kind}: {e.message}" for e in reversed(events))
        self._set("events", self._events, "content", text or "no events yet")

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
                        for side in self._hands}
        if self.helper is not None:
            try:
                self._ranked = {side: self.helper.rank(step.description, step.type_for(side), SWITCH_BUTTONS + 1)
                                for side in self._hands}
            except TypeteleError as exc:
                self.session.notice("console", f"types ranked by category only: {exc}")
        self.ranking_final.set()

    def _update_cloud(self) -> None:
        device = self.session.camera_device
        if device is None or self.live is None:
            return
        sample = device.slot.get()
        if sample is None or self._shown.get("cloud") == sample.seq:
            return
        self._shown["cloud"] = sample.seq
        points, colors = colored_cloud(sample.value)
        if len(points):
            self._cloud.points = points
            self._cloud.colors = colors


def _rate(starts: Sequence[float], window: int = 100) -> float:
    """Ticks per second over the last ``window`` tick starts."""
    n = len(starts)
    if n < 2:
        return 0.0
    first = starts[max(0, n - window)]
    last = starts[n - 1]
    return (min(window, n) - 1) / (last - first) if last > first else 0.0
