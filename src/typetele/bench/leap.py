"""The LEAP hand's bus loop against the emulator: one cycle = SYNC_WRITE of 16 goals + SYNC_READ of 16 motors.

The emulated hand runs in its own process (``typetele hw emulate leap``) on a
pseudo-terminal, as a real hand sits behind its own serial adapter; the real
:class:`~typetele.devices.leap.driver.LeapHandDriver` and dynamixel-sdk run here. A
pty has no USB latency timer, so these figures are the software's ceiling: a real
hand adds the adapter's latency (1 ms at best, 16 ms by default).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np


def _start_emulator(port_file: Path, timeout: float = 60.0) -> tuple[subprocess.Popen[bytes], str]:
    process = subprocess.Popen([sys.executable, "-m", "typetele.cli.main", "hw", "emulate", "leap", "--port-file",
                                str(port_file)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               env={**os.environ})
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if port_file.exists():
            return process, port_file.read_text().strip()
        if process.poll() is not None:
            raise RuntimeError(f"the LEAP emulator exited: {process.stderr.read().decode()[-300:]}")  # type: ignore[union-attr]
        time.sleep(0.05)
    process.kill()
    raise RuntimeError("the LEAP emulator did not start")


def run_leap_bench(*, cycles: int = 1000, threaded_seconds: float = 2.0, rate_hz: float = 100.0) -> dict[str, Any]:
    """Figures: cycles/s flat out, cycle time p50/p99 (ms), and the rate the driver's thread holds at ``rate_hz``."""
    from typetele.devices.leap.driver import LeapHandDriver

    with tempfile.TemporaryDirectory() as tmp:
        process, port = _start_emulator(Path(tmp) / "port")
        try:
            driver = LeapHandDriver(port).start(thread=False)
            try:
                rng = np.random.default_rng(0)
                low, high = driver.limits[:, 0], driver.limits[:, 1]
                times = np.empty(cycles)
                for k in range(cycles):
                    driver.command(rng.uniform(low, high))
                    t0 = time.perf_counter()
                    driver.step()
                    times[k] = time.perf_counter() - t0
            finally:
                driver.stop()
            threaded = LeapHandDriver(port, rate_hz=rate_hz).start()
            try:
                start_cycles, t0 = threaded.cycles, time.perf_counter()
                end = t0 + threaded_seconds
                while time.perf_counter() < end:
                    threaded.command(rng.uniform(low, high))
                    time.sleep(0.01)
                held = (threaded.cycles - start_cycles) / (time.perf_counter() - t0)
                healthy = threaded.status()["ok"]
            finally:
                threaded.stop()
        finally:
            process.terminate()
            process.wait(10)
    return {
        "motors": len(driver.ids),
        "cycles": cycles,
        "leap_loop_hz": round(float(cycles / times.sum()), 1),
        "cycle_ms_p50": round(float(np.percentile(times, 50) * 1e3), 3),
        "cycle_ms_p99": round(float(np.percentile(times, 99) * 1e3), 3),
        f"thread_at_{rate_hz:g}hz_held_hz": round(float(held), 1),
        "thread_ok": bool(healthy),
    }
