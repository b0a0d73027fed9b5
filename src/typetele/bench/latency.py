"""The software path from one hand-input sample to the hand command, through a real :class:`Session`.

A synthetic glove sweeps both hands; every tick the session reads the sample from
its slot, maps both hands with their current types (two interpolation mappers),
posts the targets and ticks the hand controllers, which send the command to the
simulated LEAP drivers. The plan steps back and forth every ``switch_every`` frames
so type blends are part of the path. Physics is not stepped (it is not software
latency), and the clock is simulated so nothing waits.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

PLAN = (("grasp the ball", None, "power_sphere_grasp"), ("pinch the card", "tip_pinch", "tripod_pinch"))


class _StillWrists:
    """Wrist input holding both palms where the arms are (keeps the arm watchdogs fed)."""

    def __init__(self, poses: dict[str, Any], clock: Any) -> None:
        self.poses, self.clock = poses, clock

    def start(self) -> None: ...

    def stop(self) -> None: ...

    def latest(self) -> Any:
        from typetele.devices.wrist_input import WristFrame

        return WristFrame(left=self.poses["left"], right=self.poses["right"], timestamp=self.clock())


def run_latency_bench(*, frames: int = 5000, switch_every: int = 250) -> dict[str, float]:
    """Figures in ms: p50/p99/max of the hand path and of a whole main-loop tick."""
    from typetele.devices.synthetic_hand import SyntheticHand, SyntheticHandInput, sweep_script
    from typetele.library import TypeLibrary
    from typetele.mapping.calibration import Calibration, HandCalibration
    from typetele.retrieval.plan import build_plan
    from typetele.teleop.rig import SimRig
    from typetele.teleop.session import Session, SessionConfig, type_mappers

    library = TypeLibrary.load()
    sim = SimRig(None, camera=False)
    rig = dataclasses.replace(sim.rig, advance=None, clock=None)
    now = [0.0]
    clock = lambda: now[0]  # noqa: E731
    hands = {s: SyntheticHand(side=s, tremor_m=0.0005, seed=i) for i, s in enumerate(("left", "right"))}
    calibration = Calibration(operator="bench", hands={
        s: HandCalibration(stretch=h.fingertips(0.0), contract=h.fingertips(1.0)) for s, h in hands.items()})
    glove = SyntheticHandInput(sweep_script(), left=hands["left"], right=hands["right"], clock=clock)
    wrists = _StillWrists({s: rig.world_T_palm(s) for s in ("left", "right")}, clock)
    plan = build_plan("bench", "bench", PLAN, library)
    config = SessionConfig.simulated()
    session = Session(config, rig=rig, hand_input=glove, wrist_input=wrists, plan=plan, library=library,
                      mappers=type_mappers(library, calibration, clock=clock), clock=clock)
    ticks = np.empty(frames)
    session.start()
    try:
        for i in range(frames):
            if i and i % switch_every == 0:
                session.commands.push_text("next step" if (i // switch_every) % 2 else "previous step")
            start = time.perf_counter()
            session.step()
            ticks[i] = time.perf_counter() - start
            now[0] += session.period
    finally:
        session.stop()
    path = 1e3 * np.asarray(session.hand_path_s)
    ticks *= 1e3
    return {
        "frames": float(len(path)),
        "type_switches": float(len(session.plan_runner.changes)),
        "hand_path_ms_p50": float(np.percentile(path, 50)),
        "hand_path_ms_p99": float(np.percentile(path, 99)),
        "hand_path_ms_max": float(path.max()),
        "tick_ms_p50": float(np.percentile(ticks, 50)),
        "tick_ms_p99": float(np.percentile(ticks, 99)),
    }
