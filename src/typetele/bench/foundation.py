"""Foundation figures: import time, library load time, fingertip FK of both LEAP hands."""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from typing import Any

import numpy as np


def _import_seconds(runs: int = 5) -> float:
    """Median time (s) that ``import typetele`` takes in a fresh interpreter."""
    code = "import time; t = time.perf_counter(); import typetele; print(time.perf_counter() - t)"
    samples = [
        float(subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout)
        for _ in range(runs)
    ]
    return statistics.median(samples)


def run_foundation_bench(repeats: int = 20000) -> dict[str, Any]:
    """Measure the foundation figures; returns a flat dict of numbers."""
    from typetele.kinematics import BimanualFingertipFK
    from typetele.library import TypeLibrary
    from typetele.robots import load_hand

    import_s = _import_seconds()
    TypeLibrary.load([])  # warm the file cache
    loads = []
    for _ in range(5):
        start = time.perf_counter()
        library = TypeLibrary.load([])
        loads.append(time.perf_counter() - start)
    fk = BimanualFingertipFK(load_hand("leap_left"), load_hand("leap_right"))
    rng = np.random.default_rng(0)
    q = rng.uniform(0.0, 1.0, (64, 16))
    for i in range(200):
        fk.positions(q[i % 64], q[(i + 1) % 64])
    start = time.perf_counter()
    for i in range(repeats):
        fk.positions(q[i % 64], q[(i + 7) % 64])
    fk_us = (time.perf_counter() - start) / repeats * 1e6
    return {
        "import_typetele_s": round(import_s, 5),
        "library_types": len(library),
        "library_load_ms": round(statistics.median(loads) * 1000, 2),
        "bimanual_fingertip_fk_us": round(fk_us, 3),
        "targets": "import < 0.3 s, library load < 100 ms, FK < 10 us",
    }
