"""A live session on wall-clock time, measured: glove-to-command latency, the control loop, and the console's cost.

Each mode runs ``typetele teleop --hand synthetic --wrist scripted`` in process on the
simulated robot (the synthetic glove streams at 100 Hz, stamped on the session
clock) and measures, over ``seconds`` after a warm-up:

- ``hand_latency_ms``: a glove sample's age when the hand command carrying it has
  gone to the hand driver (polling, waking the loop, mapping, the controller);
  ``slot_to_command_ms`` leaves out the polling, ``hand_compute_ms`` is the mapping
  and the controller alone;
- ``tick_ms``: one session-loop tick (commands, wrists, hands, health, physics);
- ``period_jitter_ms``: how far each tick's start is from one period after the last;
- ``console_hz`` and ``console_update_ms``: page refreshes per second and their wall time in the
  session's process; ``console_update_cpu_ms`` the CPU time the update thread took for each
  (what the update holds of the session process; the page is served from a process of its own).

The window starts once the console's ranking is final (the helper process has loaded its
embedding model, a few seconds of one core) and ``warmup_s`` later: a steady session.

Modes: ``none`` (no console, no camera), ``console`` (the console serving, with the
camera drawing its point cloud, no page open) and ``browser`` (the same with the page
open in headless Chromium; without a GPU Chromium draws WebGL on the same CPU).

Hands: ``synthetic`` (the glove above, in the session's process) or ``rokoko``: the
session's real Rokoko receiver on a UDP port, fed Studio's JSON v3 datagrams at 100 Hz
by a sender process of its own (:mod:`typetele.bench.studio_sender`); a sample's age
then counts from its datagram's receipt, parsing included.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

MODES = ("none", "console", "browser")
HANDS = ("synthetic", "rokoko")
GLOVE_HZ = 100.0


def _ms(values: Any) -> dict[str, float]:
    a = 1e3 * np.asarray(values, dtype=np.float64)
    if a.size == 0:
        return {"p50": float("nan"), "p99": float("nan"), "max": float("nan")}
    return {"p50": round(float(np.percentile(a, 50)), 3), "p99": round(float(np.percentile(a, 99)), 3),
            "max": round(float(a.max()), 3)}


def _window(values: Any, start: int) -> list[float]:
    return list(values)[start:]


def _free_udp_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@contextlib.contextmanager
def _studio_glove(folder: Path, seconds: float) -> Iterator[dict[str, Any]]:
    """``LiveConfig`` fields for a Rokoko glove fed by a Studio stand-in process, streaming while inside."""
    from typetele.devices.synthetic_hand import SyntheticHand
    from typetele.teleop.live_devices import synthetic_calibration

    hands = {s: SyntheticHand(side=s) for s in ("left", "right")}  # type: ignore[arg-type]
    path = synthetic_calibration(hands, operator="studio stand-in").save(folder / "calibration.json")
    port = _free_udp_port()
    sender = subprocess.Popen([sys.executable, "-m", "typetele.bench.studio_sender", "--port", str(port),
                               "--rate", str(GLOVE_HZ), "--seconds", str(seconds)])
    try:
        yield {"hand": "rokoko", "calibration": path, "rokoko_port": port}
    finally:
        sender.terminate()
        sender.wait(10)


def run_mode(mode: str, *, seconds: float, warmup_s: float, log: Any, hand: str = "synthetic") -> dict[str, Any]:
    """Figures of one mode with one hand input (see the module docstring)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from typetele.errors import UnknownNameError

    if mode not in MODES:
        raise UnknownNameError("bench live mode", mode, MODES)
    if hand not in HANDS:
        raise UnknownNameError("bench live hand", hand, HANDS)
    if hand == "synthetic":
        return _run_mode(mode, {}, seconds=seconds, warmup_s=warmup_s, log=log)
    with tempfile.TemporaryDirectory() as folder, _studio_glove(Path(folder), seconds + 600.0) as glove:
        figures = _run_mode(mode, glove, seconds=seconds, warmup_s=warmup_s, log=log)
    if "error" not in figures and figures["samples_mapped"] < 0.5 * GLOVE_HZ * seconds:
        figures["error"] = (f"only {figures['samples_mapped']} glove datagrams mapped in {seconds:.0f} s "
                            f"(the sender streams {GLOVE_HZ:.0f} a second)")
    return figures


def _run_mode(mode: str, device: dict[str, Any], *, seconds: float, warmup_s: float, log: Any) -> dict[str, Any]:
    from typetele.teleop.live import LiveConfig, prepare, run_live

    prepared = prepare(LiveConfig(console=mode != "none", console_port=0, width=320, height=240, **device))
    marks: dict[str, Any] = {}

    def measure(session: Any, console: Any) -> None:
        def work() -> None:
            try:
                if console is not None and not console.ranking_final.wait(120):
                    raise TimeoutError("the console's type ranking did not finish within 120 s")
                time.sleep(warmup_s)
                if mode == "browser":
                    from typetele.viewer.browser import console_page

                    start = time.perf_counter()
                    with console_page(console.url) as page:
                        marks["page_load_s"] = round(time.perf_counter() - start, 2)
                        _measure_window(session, console, seconds, marks)
                        page.title()
                else:
                    _measure_window(session, console, seconds, marks)
            except BaseException as exc:  # reported with the figures
                marks["error"] = f"{type(exc).__name__}: {exc}"
            finally:
                session.request_end("benchmark done")

        threading.Thread(target=work, name="bench-live", daemon=True).start()

    log(f"bench live: mode {mode}, hand {device.get('hand', 'synthetic')} "
        f"({seconds:.0f} s after a {warmup_s:.0f} s warm-up)")
    run_live(prepared, log=lambda text: None, on_start=measure)
    if "error" in marks:
        return {"error": marks["error"]}
    return marks["figures"] | ({"page_load_s": marks["page_load_s"]} if "page_load_s" in marks else {})


def _measure_window(session: Any, console: Any, seconds: float, marks: dict[str, Any]) -> None:
    lat0, tick0, start0 = len(session.hand_latency_s), len(session.tick_s), len(session.tick_start)
    slot0, path0 = len(session.slot_to_command_s), len(session.hand_path_s)
    upd0 = len(console.update_times) if console is not None else 0
    t0 = time.perf_counter()
    time.sleep(seconds)
    elapsed = time.perf_counter() - t0
    starts = np.asarray(_window(session.tick_start, start0))
    period = session.period
    jitter = np.abs(np.diff(starts) - period) if len(starts) > 1 else np.zeros(0)
    figures: dict[str, Any] = {
        "samples_mapped": len(session.hand_latency_s) - lat0,
        "hand_latency_ms": _ms(_window(session.hand_latency_s, lat0)),
        "slot_to_command_ms": _ms(_window(session.slot_to_command_s, slot0)),
        "hand_compute_ms": _ms(_window(session.hand_path_s, path0)),
        "tick_ms": _ms(_window(session.tick_s, tick0)),
        "loop_hz": round((len(starts) - 1) / (starts[-1] - starts[0]), 1) if len(starts) > 1 else 0.0,
        "period_jitter_ms": _ms(jitter),
    }
    if console is not None:
        updates = list(console.update_times)[upd0:]
        costs = list(console.update_cost_s)[upd0:]
        cpu = list(console.update_cpu_s)[upd0:]
        figures["console_hz"] = round(len(updates) / elapsed, 1)
        figures["console_update_ms"] = _ms(costs)
        figures["console_update_cpu_ms"] = _ms(cpu)
        figures["console_clients"] = console.clients
    marks["figures"] = figures


def run_live_bench(*, seconds: float = 20.0, modes: tuple[str, ...] = MODES, warmup_s: float = 3.0,
                   hand: str = "synthetic", log: Any = print) -> dict[str, Any]:
    """Figures per mode, flattened as ``<mode>.<figure>[.<p50|p99|max>]``."""
    out: dict[str, Any] = {"seconds": seconds, "hand": hand, "cpus": os.cpu_count(),
                           "load_1min": round(os.getloadavg()[0], 2)}
    for mode in modes:
        for key, value in run_mode(mode, seconds=seconds, warmup_s=warmup_s, log=log, hand=hand).items():
            if isinstance(value, dict):
                for stat, number in value.items():
                    out[f"{mode}.{key}.{stat}"] = number
            else:
                out[f"{mode}.{key}"] = value
    out["load_1min_after"] = round(os.getloadavg()[0], 2)
    return out
