"""The console's page, served from a child interpreter: viser, the token gate, and the changes the session sends.

Serialising the scene and the panels, and serving them over the WebSocket, holds an
interpreter lock for milliseconds at a time; in the session's process that lock would
delay the control loop. :class:`~typetele.viewer.console.OperatorConsole` therefore runs
this module as ``python -m typetele.viewer.console_page READ_FD WRITE_FD``. It only
shows what the session sends and reports what the operator does:

* in: ``("init", settings)`` once, then ``("update", changes)`` (only what changed),
  ``("query", None)`` (answered with what the page shows) and ``None`` (end);
* out: ``("ready", {"port", "url"})`` or ``("failed", text)``, ``("clients", n)``,
  ``("action", (kind, args))`` for a button, the dropdown or the command box, and
  ``("state", shown)``.

The keys of ``changes`` (and of ``shown``): ``poses`` {body id: (pos (3,) m, wxyz (4,))},
``cloud`` (an :class:`~typetele.core.drivers.RGBDFrame`, already :func:`subsampled`), the markdown texts ``status``,
``plan``, ``health``, ``recording``, ``events``, and per hand ``SIDE.type`` (markdown),
``SIDE.image`` ((H, W, 3) uint8), ``SIDE.ratios`` (five 0..1 values), ``SIDE.buttons``
(:data:`SWITCH_BUTTONS` labels, ``"-"`` for none).
"""

from __future__ import annotations

import contextlib
import io
import os
import threading
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.robots.fingers import FINGERS

SIDES = ("left", "right")
SWITCH_BUTTONS = 6
CLOUD_POINTS = 6000
CLOUD_STRIDE = 4  # px
MESH_RESOLUTION = 4e-3  # m (the camera's own fast-mode grid): both robots in about 120k triangles
TEXTS = ("status", "plan", "health", "recording", "events")
CHILD_NICENESS = 5  # the page yields the CPU to the session's process when both want it


def colored_cloud(frame: Any, *, stride: int = CLOUD_STRIDE, limit: int = CLOUD_POINTS,
                  rng: np.random.Generator | None = None) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint8]]:
    """(N, 3) world points and (N, 3) RGB of a camera frame, every ``stride``-th pixel, at most ``limit``."""
    points = frame.point_cloud(frame="world", stride=stride)
    valid = frame.depth[::stride, ::stride] > 0
    colors = frame.rgb[::stride, ::stride][valid]
    if len(points) > limit:
        pick = (rng or np.random.default_rng(0)).choice(len(points), limit, replace=False)
        points, colors = points[pick], colors[pick]
    return points.astype(np.float32), np.ascontiguousarray(colors, dtype=np.uint8)


def subsampled(frame: Any, stride: int = CLOUD_STRIDE) -> Any:
    """Every ``stride``-th pixel of an RGBD frame, as a frame whose intrinsics give the very same points.

    Pixel ``u'`` of the result is pixel ``stride * u'`` of ``frame``; with the pixel centre at ``u + 0.5``,
    ``fx' = fx / stride`` and ``cx' = 0.5 - (0.5 - cx) / stride`` (the same for y).
    """
    from typetele.core.drivers import CameraIntrinsics, RGBDFrame

    k = frame.intrinsics
    depth = np.ascontiguousarray(frame.depth[::stride, ::stride])
    small = CameraIntrinsics(depth.shape[1], depth.shape[0], k.fx / stride, k.fy / stride,
                             0.5 - (0.5 - k.cx) / stride, 0.5 - (0.5 - k.cy) / stride)
    return RGBDFrame(rgb=np.ascontiguousarray(frame.rgb[::stride, ::stride]), depth=depth, intrinsics=small,
                     world_T_camera=frame.world_T_camera, stamp=frame.stamp)


class ConsolePage:
    """The viser server, its gate, the scene and the panel of one console (see the module docstring).

    Args:
        settings: ``host``, ``port``, ``token`` (the gate's), ``sides`` (hands shown), ``type_ids`` (the
            library's, for the dropdown), ``model`` (the simulation's ``MjModel`` or ``None``: no robot),
            ``mesh_resolution`` (m).
        act: called with ``(kind, args)`` for what the operator does: ``("switch", (side, type_id))``,
            ``("say", (text,))``, ``("estop", ())``, ``("end", ())``.
        clients: called with the number of open pages when it changes.
    """

    def __init__(self, settings: dict[str, Any], act: Callable[[str, tuple[Any, ...]], None],
                 clients: Callable[[int], None]) -> None:
        self.settings = settings
        self.sides: Sequence[str] = tuple(settings["sides"])
        self.type_ids = tuple(settings["type_ids"])
        self._act, self._report_clients = act, clients
        self.server: Any = None
        self.gate: Any = None
        self.clients = 0
        self._clients_lock = threading.Lock()
        self._bodies: dict[int, Any] = {}
        self._hands: dict[str, dict[str, Any]] = {}
        self.shown: dict[str, Any] = {}

    def start(self) -> dict[str, Any]:
        """Serve the page; ``{"port", "url"}`` of the gate."""
        import viser

        from typetele.viewer.gate import TokenGate

        with contextlib.redirect_stdout(io.StringIO()):  # viser prints its own banner; the session prints the URL
            self.server = viser.ViserServer(host="127.0.0.1", port=0, label="TypeTele", verbose=False)
        self.gate = TokenGate(self.server.get_port(), token=self.settings["token"], host=self.settings["host"],
                              port=self.settings["port"])
        self.gate.start()
        self.server.on_client_connect(lambda client: self._count(+1))
        self.server.on_client_disconnect(lambda client: self._count(-1))
        self._build_scene(self.settings.get("model"), self.settings.get("mesh_resolution", MESH_RESOLUTION))
        self._build_panel()
        return {"port": self.gate.port, "url": self.gate.url}

    def stop(self, timeout_s: float = 3.0) -> None:
        if self.gate is not None:
            self.gate.stop()
        if self.server is not None:
            # viser's thread prints "Server stopped" when it ends; wait for it so that it never lands after the
            # session's last (JSON) line on the shared stdout
            thread = getattr(getattr(self.server, "_websock_server", None), "_server_thread", None)
            with contextlib.redirect_stdout(io.StringIO()):
                self.server.stop()
                if thread is not None:
                    thread.join(timeout_s)
            self.server = None

    def _count(self, delta: int) -> None:
        with self._clients_lock:
            self.clients += delta
            self._report_clients(self.clients)

    # ------------------------------------------------------------------ building the page
    def _build_scene(self, model: Any, resolution: float) -> None:
        scene = self.server.scene
        self.server.initial_camera.position = (-0.9, 0.0, 1.5)
        self.server.initial_camera.look_at = (0.45, 0.0, 0.75)
        self.server.initial_camera.up = (0.0, 0.0, 1.0)
        scene.set_up_direction("+z")
        scene.add_grid("/floor", width=3.0, height=3.0, cell_size=0.25, position=(0.4, 0.0, 0.0))
        self._cloud = scene.add_point_cloud("/camera/points", np.zeros((1, 3), np.float32),
                                            np.zeros((1, 3), np.uint8), point_size=0.004, point_shape="circle")
        if model is None:
            return
        from typetele.viewer.meshes import body_meshes

        for k, mesh in enumerate(body_meshes(model, resolution=resolution)):
            if mesh.body not in self._bodies:
                self._bodies[mesh.body] = scene.add_frame(f"/robot/{mesh.name}", show_axes=False)
            scene.add_mesh_simple(f"/robot/{mesh.name}/part{k}", mesh.vertices, mesh.faces, color=mesh.color,
                                  opacity=None if mesh.opacity >= 0.99 else mesh.opacity, side="double",
                                  cast_shadow=False, receive_shadow=False)
        self.shown["robot_bodies"] = len(self._bodies)

    def _build_panel(self) -> None:
        gui = self.server.gui
        self._texts: dict[str, Any] = {"status": gui.add_markdown("starting")}
        estop = gui.add_button("E-STOP", color="red", hint="Emergency stop: arms and hands hold now")
        estop.on_click(lambda _: self._act("estop", ()))
        resume = gui.add_button("Resume", hint="Release the emergency stop")
        resume.on_click(lambda _: self._act("say", ("resume",)))
        end = gui.add_button("End session", color="gray", hint="Stop the arms, close the recording, end")
        end.on_click(lambda _: self._act("end", ()))
        with gui.add_folder("Plan"):
            self._texts["plan"] = gui.add_markdown("")
            steps = gui.add_button_group("Step", ("Previous step", "Next step"))
            steps.on_click(lambda event: self._act("say", (str(event.target.value).lower(),)))
        for side in self.sides:
            with gui.add_folder(f"{side.capitalize()} hand"):
                parts: dict[str, Any] = {"type": gui.add_markdown("")}
                parts["image"] = gui.add_image(np.full((80, 160, 3), 255, np.uint8), label="stretch | contract")
                parts["ratios"] = [gui.add_slider(f, min=0.0, max=1.0, step=0.01, initial_value=0.0, disabled=True)
                                   for f in FINGERS]
                gui.add_markdown("switch type (ranked for this step):")
                buttons = []
                for _ in range(SWITCH_BUTTONS):
                    button = gui.add_button("-")
                    button.on_click(lambda event, side=side: self._switch(side, event.target.label))
                    buttons.append(button)
                parts["buttons"] = buttons
                every = gui.add_dropdown("any type", ("-", *self.type_ids), initial_value="-")
                every.on_update(lambda event, side=side: self._picked(side, event.target))
                self._hands[side] = parts
        with gui.add_folder("Devices"):
            self._texts["health"] = gui.add_markdown("")
        with gui.add_folder("Recording"):
            self._texts["recording"] = gui.add_markdown("")
            record = gui.add_button_group("Episode", ("Start", "Stop", "Discard"))
            record.on_click(lambda event: self._act("say", (
                {"Start": "start recording", "Stop": "stop recording", "Discard": "discard"}[event.target.value],)))
        with gui.add_folder("Command"):
            self._command = gui.add_text("say", initial_value="", hint="e.g. switch right to tip pinch")
            send = gui.add_button("Send")
            send.on_click(lambda _: self._send())
        with gui.add_folder("Events"):
            self._texts["events"] = gui.add_markdown("")

    def _switch(self, side: str, type_id: str) -> None:
        if type_id in self.type_ids:
            self._act("switch", (side, type_id))

    def _picked(self, side: str, dropdown: Any) -> None:
        if dropdown.value in self.type_ids:
            self._switch(side, dropdown.value)
            dropdown.value = "-"

    def _send(self) -> None:
        text = self._command.value
        self._command.value = ""
        if text.strip():
            self._act("say", (text.strip(),))

    # ------------------------------------------------------------------ showing the session's changes
    def apply(self, changes: dict[str, Any]) -> None:
        """Show ``changes`` (keys as in the module docstring; an unknown key is ignored)."""
        cloud = changes.pop("cloud", None)
        with self.server.atomic():
            for body, (pos, wxyz) in changes.pop("poses", {}).items():
                handle = self._bodies.get(body)
                if handle is not None:
                    handle.position = pos
                    handle.wxyz = wxyz
                    self.shown["poses_shown"] = self.shown.get("poses_shown", 0) + 1
            for key, value in changes.items():
                self._show(key, value)
        if cloud is not None:
            points, colors = colored_cloud(cloud, stride=1)
            if len(points):
                self._cloud.points = points
                self._cloud.colors = colors
                self.shown["cloud_points"] = len(points)
                self.shown["cloud_top_z"] = float(points[:, 2].max())
                self.shown["cloud_finite"] = bool(np.all(np.isfinite(points)))

    def _show(self, key: str, value: Any) -> None:
        if key in TEXTS:
            self._texts[key].content = value
        else:
            side, _, part = key.partition(".")
            parts = self._hands.get(side)
            if parts is None:
                return
            if part == "type":
                parts["type"].content = value
            elif part == "image":
                parts["image"].image = value
                value = list(np.shape(value))
            elif part == "ratios":
                for slider, ratio in zip(parts["ratios"], value, strict=True):
                    slider.value = ratio
            elif part == "buttons":
                for button, label in zip(parts["buttons"], value, strict=True):
                    button.label = label
            else:
                return
        self.shown[key] = value


def _serve(requests: Any, answers: Any) -> None:
    """The child's loop: build the page from ``init``, then apply updates until ``None`` or the pipe closes."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from typetele.core.child_process import yield_cpu

    yield_cpu(CHILD_NICENESS)
    lock = threading.Lock()

    def send(message: tuple[str, Any]) -> None:
        with lock, contextlib.suppress(OSError, ValueError):
            answers.send(message)

    try:
        kind, settings = requests.recv()
    except (EOFError, OSError):
        return
    page = ConsolePage(settings, lambda action, args: send(("action", (action, args))),
                       lambda n: send(("clients", n)))
    try:
        send(("ready", page.start()))
    except Exception as exc:
        send(("failed", f"{type(exc).__name__}: {exc}"))
        page.stop()
        return
    try:
        while True:
            try:
                message = requests.recv()
            except (EOFError, OSError):
                return
            if message is None:
                return
            kind, payload = message
            if kind == "update":
                page.apply(payload)
            elif kind == "query":
                send(("state", dict(page.shown, clients=page.clients)))
    except Exception as exc:
        send(("failed", f"{type(exc).__name__}: {exc}"))
    finally:
        page.stop()


if __name__ == "__main__":  # the child: python -m typetele.viewer.console_page READ_FD WRITE_FD
    from typetele.core.child_process import child_connections

    _serve(*child_connections())
