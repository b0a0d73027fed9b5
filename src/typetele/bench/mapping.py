"""``typetele bench mapping``: the type-guided mapper against the dex-retargeting baseline.

One stream of N bimanual synthetic frames (a finger sweep with tremor) goes
through both mappers in the same process; each is warmed up on a few frames first
and timed over the whole stream with ``time.perf_counter``.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from typetele.devices.hand_input import HandFrame
from typetele.devices.synthetic_hand import SyntheticHand, synthetic_stream
from typetele.library import ManipulationType, TypeLibrary, parse_type
from typetele.mapping.base import HandMapper
from typetele.mapping.calibration import Calibration, HandCalibration
from typetele.mapping.interpolation import DEFAULT_HANDS, InterpolationMapper
from typetele.robots import load_hand

WARMUP_FRAMES = 10


def bench_type() -> ManipulationType:
    """A stand-in type (postures from the LEAP joint ranges) for a library without LEAP types."""
    postures = {}
    for hand in DEFAULT_HANDS.values():
        model = load_hand(hand)
        lo, hi = model.joint_limits[:, 0], model.joint_limits[:, 1]
        postures[hand] = {
            "stretch": model.mapping(lo + 0.3 * (hi - lo)),
            "contract": model.mapping(lo + 0.8 * (hi - lo)),
        }
    return parse_type(
        {
            "id": "bench_power",
            "name": "Bench Power",
            "category": "general_grasp",
            "description": "benchmark stand-in",
            "attributes": {
                "hand_posture": "all fingers flex",
                "object_categories": ["any"],
                "contact_parts": ["fingers"],
                "part_geometry": ["any"],
                "grasp_direction": "any",
                "purpose": ["benchmark"],
            },
            "roles": {"hand": {"postures": postures}},
        },
        source="<bench>",
    )


def pick_type(library: TypeLibrary, type_id: str | None) -> tuple[TypeLibrary, str]:
    """``type_id``, else the first library type with postures for both LEAP hands, else :func:`bench_type`."""
    if type_id is not None:
        library.get(type_id)
        return library, type_id
    wanted = set(DEFAULT_HANDS.values())
    for kind in library:
        if wanted <= set(kind.hands):
            return library, kind.id
    stand_in = bench_type()
    return library.with_type(stand_in), stand_in.id


def synthetic_calibration() -> Calibration:
    """The calibration of the synthetic operator that produces the benchmark stream."""
    hands = {"left": SyntheticHand(side="left"), "right": SyntheticHand(side="right")}
    return Calibration(
        operator="synthetic",
        hands={s: HandCalibration(stretch=h.fingertips(0.0), contract=h.fingertips(1.0)) for s, h in hands.items()},
    )


def time_mapper(mapper: HandMapper, frames: list[HandFrame]) -> tuple[float, np.ndarray]:
    """Microseconds per frame over ``frames`` (after a warm-up), and the last frame's targets."""
    for frame in frames[:WARMUP_FRAMES]:
        mapper.map(frame)
    mapper.reset()
    start = time.perf_counter()
    for frame in frames:
        out = mapper.map(frame)
    elapsed = time.perf_counter() - start
    return elapsed / len(frames) * 1e6, out.q


def run_mapping_bench(frames: int = 1000, type_id: str | None = None, seed: int = 0) -> dict[str, Any]:
    """Both mappers over the same ``frames`` bimanual frames; returns the figures and details."""
    from typetele.mapping.retargeting import VectorRetargetingMapper

    stream = synthetic_stream(frames, tremor_m=0.0005, seed=seed)
    library, chosen = pick_type(TypeLibrary.load(), type_id)
    ours = InterpolationMapper(library, synthetic_calibration(), type_id=chosen)
    t0 = time.perf_counter()
    baseline = VectorRetargetingMapper()
    baseline_build_s = time.perf_counter() - t0
    ours_us, ours_q = time_mapper(ours, stream)
    base_us, base_q = time_mapper(baseline, stream)
    return {
        "figures": {
            "frames": frames,
            "typetele_us_per_frame": round(ours_us, 3),
            "dex_retargeting_us_per_frame": round(base_us, 1),
            "speedup": round(base_us / ours_us, 1),
        },
        "details": {
            "type": chosen,
            "hands": ", ".join(DEFAULT_HANDS.values()),
            "baseline_build_s": round(baseline_build_s, 2),
            "targets_finite": bool(np.all(np.isfinite(ours_q)) and np.all(np.isfinite(base_q))),
        },
    }
