"""Arm faults on the simulated rig: floods of non-finite targets, a control thread that dies or stalls.

``flood``: one :class:`~typetele.control.ArmController` drives a simulated arm (real
MuJoCo physics, stepped with the controller on simulated time) to a valid target, is
then flooded with NaN/inf/zero-quaternion targets, and is given a valid target again.
Every twist the arm's driver receives is checked; the goal is that none is non-finite
and that the arm follows again after the flood.

``dead`` and ``stalled``: a real-time :class:`~typetele.teleop.session.Session` with
its arm control threads drives both simulated arms towards a far target; once the
right arm cruises, its driver starts raising (the thread dies) or blocks (the thread
stalls). Measured: wall time from the fault to the driver's ``stop()``, and the palm's
travel and time to rest afterwards (simulated time).
"""

from __future__ import annotations

import contextlib
import dataclasses
import threading
import time
from collections.abc import Callable
from types import SimpleNamespace
from typing import Any

import numpy as np

from typetele.core.drivers import ArmDriver
from typetele.core.pose import Pose
from typetele.errors import TypeteleError

FAULT_MODES = ("raise", "block")
REST_TOLERANCE_M = 2e-4  # the palm is at rest once it stays within this of where it ends, m


class FaultyArm:
    """Fault injection around a real arm driver: after ``fail_after`` pose reads, every read raises
    (``mode="raise"``) or blocks until :meth:`release` (``"block"``). Counts the non-finite twists it is sent.

    Attributes:
        nonfinite_received: twists with NaN/inf that reached this driver (each is refused).
        fault_at, stopped_at: ``time.perf_counter()`` at the fault and at the first ``stop()`` after it.
    """

    def __init__(self, inner: ArmDriver, *, fail_after: int | None = None, mode: str = "raise") -> None:
        if mode not in FAULT_MODES:
            raise TypeteleError(f"fault mode must be one of {', '.join(FAULT_MODES)}, got {mode!r}")
        self.inner, self.fail_after, self.mode = inner, fail_after, mode
        self.reads = 0
        self.sent = 0
        self.nonfinite_received = 0
        self.fault_at: float | None = None
        self.stopped_at: float | None = None
        self._release = threading.Event()

    def send_twist(self, linear: Any, angular: Any) -> None:
        self.sent += 1
        if not (np.isfinite(linear).all() and np.isfinite(angular).all()):
            self.nonfinite_received += 1
            raise TypeteleError(f"non-finite twist reached the driver: {linear}, {angular}")
        self.inner.send_twist(linear, angular)

    def read_pose(self) -> Pose:
        self.reads += 1
        if self.fail_after is not None and self.reads > self.fail_after:
            if self.fault_at is None:
                self.fault_at = time.perf_counter()
            if self.mode == "raise":
                raise ConnectionError("arm link lost (injected fault)")
            self._release.wait()
        return self.inner.read_pose()

    def stop(self) -> None:
        if self.fault_at is not None and self.stopped_at is None:
            self.stopped_at = time.perf_counter()
        stop = getattr(self.inner, "stop", None)
        if callable(stop):
            stop()
        else:
            self.inner.send_twist(np.zeros(3), np.zeros(3))

    def release(self) -> None:
        """Let a blocked read return (so that its thread can end)."""
        self._release.set()


def bad_targets(count: int, rng: np.random.Generator) -> list[Any]:
    """``count`` pose-like targets (``pos``, ``quat``) that are no pose: NaN, +-inf, 1e400 or a zero quaternion."""
    kinds = (
        lambda p, q: (np.where(np.arange(3) == rng.integers(3), np.nan, p), q),
        lambda p, q: (p * np.inf, q),
        lambda p, q: (p, np.full(4, np.nan)),
        lambda p, q: (p, np.zeros(4)),
        lambda p, q: (p, np.array([float("1e400"), 0.0, 0.0, 0.0])),
        lambda p, q: (np.array([float("1e400"), 0.0, 0.0]), q),
    )
    targets = []
    for i in range(count):
        pos, quat = kinds[i % len(kinds)](rng.normal(size=3), np.array([1.0, 0.0, 0.0, 0.0]))
        targets.append(SimpleNamespace(pos=pos, quat=quat))
    return targets


def run_flood_bench(*, floods: int = 10_000, seed: int = 0, workspace: bool = True) -> dict[str, Any]:
    """Flood one controller on a simulated arm with ``floods`` non-finite targets between valid ones."""
    from typetele.control.arm_controller import ArmControlConfig, ArmController
    from typetele.sim.workspace import table_workspace
    from typetele.teleop.rig import SimRig

    sim = SimRig(None, camera=False)
    try:
        arm = FaultyArm(sim.world.arms["right"])
        t = [0.0]
        config = ArmControlConfig(workspace=table_workspace("right") if workspace else None)
        ctl = ArmController(arm, config, clock=lambda: t[0], name="right arm")
        start = arm.read_pose()

        def run(seconds: float, target: Pose | None, bad: list[Any]) -> None:
            steps = round(seconds * config.rate_hz)
            per_tick = -(-len(bad) // steps) if bad else 0
            for k in range(steps):
                if target is not None:
                    ctl.set_target(target, stamp=t[0])
                for item in bad[k * per_tick:(k + 1) * per_tick]:
                    ctl.set_target(item, stamp=t[0])
                ctl.tick(t[0])
                sim.advance(1.0 / config.rate_hz)
                t[0] += 1.0 / config.rate_hz

        away = Pose(start.pos + np.array([0.10, 0.05, 0.05]), start.quat)
        run(1.0, away, [])  # cruising towards a valid target
        run(1.0, None, bad_targets(floods, np.random.default_rng(seed)))
        speed_after_flood = float(np.linalg.norm(ctl.last_twist[:3]))
        back = Pose(start.pos, start.quat)
        run(3.0, back, [])
        error = float(np.linalg.norm(arm.read_pose().pos - back.pos))
    finally:
        sim.close()
    return {
        "nonfinite_sent": floods,
        "rejected": ctl.rejected_targets,
        "reached_driver": arm.nonfinite_received,
        "twists_sent": arm.sent,
        "nonfinite_twists_replaced": ctl.nonfinite_twists,
        "speed_after_flood_m_s": round(speed_after_flood, 6),
        "recovered_error_mm": round(1e3 * error, 3),
        "fault": ctl.fault,
    }


class FixedInputs:
    """Wrist and hand input in one: both wrists at fixed targets (``wrists``, world frame; settable) and
    both hands at a fixed flexion, a fresh sample on every read. ``hand`` is the hand-input face."""

    def __init__(self, wrists: dict[str, Any], clock: Callable[[], float], *, flexion: float = 0.2) -> None:
        from typetele.devices.synthetic_hand import SyntheticHand

        self.wrists, self.clock, self.flexion = wrists, clock, flexion
        self.hands = {s: SyntheticHand(side=s, seed=i) for i, s in enumerate(("left", "right"))}  # type: ignore[arg-type]
        self.hand = SimpleNamespace(start=self.start, stop=self.stop, latest=self.latest_hands)

    def start(self) -> None: ...

    def stop(self) -> None: ...

    def latest(self) -> Any:
        from typetele.devices.wrist_input import WristFrame

        return WristFrame(left=self.wrists["left"], right=self.wrists["right"], timestamp=self.clock())

    def latest_hands(self) -> Any:
        from typetele.devices.hand_input import HandFrame

        return HandFrame.from_hands(self.clock(), left=self.hands["left"].fingertips(self.flexion),
                                    right=self.hands["right"].fingertips(self.flexion))


def sim_session(sim: Any, *, config: Any, arms: dict[str, ArmDriver] | None = None, library: Any = None,
                offset: tuple[float, float, float] = (0.25, 0.0, 0.1)) -> tuple[Any, FixedInputs]:
    """A :class:`~typetele.teleop.session.Session` on ``sim`` (a :class:`~typetele.teleop.rig.SimRig`) whose
    wrists hold each palm's start pose moved by ``offset`` (world, m); ``arms`` replace the rig's drivers."""
    from typetele.library import TypeLibrary
    from typetele.mapping.calibration import Calibration, HandCalibration
    from typetele.retrieval.plan import build_plan
    from typetele.teleop.session import Session, type_mappers

    library = library or TypeLibrary.load()
    rig = dataclasses.replace(sim.rig, arms={**sim.rig.arms, **(arms or {})})
    palms = {s: sim.rig.world_T_palm(s) for s in ("left", "right")}
    clock = time.perf_counter if config.realtime else sim.rig.clock
    inputs = FixedInputs({s: Pose(p.pos + np.asarray(offset), p.quat) for s, p in palms.items()}, clock)
    calibration = Calibration(operator="bench", hands={
        s: HandCalibration(stretch=h.fingertips(0.0), contract=h.fingertips(1.0)) for s, h in inputs.hands.items()})
    plan = build_plan("bench", "bench", (("grasp the ball", None, "power_sphere_grasp"),), library)
    session = Session(config, rig=rig, hand_input=inputs.hand, wrist_input=inputs, plan=plan,  # type: ignore[arg-type]
                      library=library, mappers=type_mappers(library, calibration, clock=clock))
    return session, inputs


def run_thread_fault_bench(mode: str = "raise", *, cruise_s: float = 1.0, after_s: float = 1.5) -> dict[str, Any]:
    """A real-time session whose right arm's driver raises (``raise``) or blocks (``block``) while cruising."""
    from typetele.teleop.rig import SimRig
    from typetele.teleop.session import Session, SessionConfig

    sim = SimRig(None, camera=False)
    arm = FaultyArm(sim.world.arms["right"], mode=mode)
    session, _ = sim_session(sim, config=SessionConfig(device_threads=False), arms={"right": arm})
    track: list[tuple[float, float, np.ndarray]] = []  # (wall s, simulated s, right palm position m)

    def watch(s: Session) -> bool:
        track.append((time.perf_counter(), sim.time, sim.rig.world_T_palm("right").pos.copy()))
        return False

    session.start()
    try:
        session.run(duration_s=cruise_s, until=watch)
        (_, t0, p0), (_, t1, p1) = track[-11], track[-1]
        cruise_speed = float(np.linalg.norm(p1 - p0) / max(t1 - t0, 1e-9))
        arm.fail_after = arm.reads  # the next read fails
        session.run(duration_s=after_s, until=watch)
    finally:
        arm.release()
        with contextlib.suppress(TypeteleError):  # the dead thread's error, already an arm_fault event
            session.stop()
        sim.close()
    faults = [e.message for e in session.events if e.kind == "arm_fault"]
    travel, rest = _travel_and_rest(track, arm.fault_at)
    return {
        "mode": mode,
        "cruise_speed_m_s": round(cruise_speed, 4),
        "stop_ms": None if arm.stopped_at is None or arm.fault_at is None
        else round(1e3 * (arm.stopped_at - arm.fault_at), 3),
        "travel_after_fault_mm": None if travel is None else round(1e3 * travel, 2),
        "rest_after_fault_ms": None if rest is None else round(1e3 * rest, 1),
        "estop": session.estop.engaged,
        "fault_event": faults[0] if faults else None,
    }


def _travel_and_rest(track: list[tuple[float, float, np.ndarray]],
                     fault_at: float | None) -> tuple[float | None, float | None]:
    """Palm travel (m) from the last watched tick before the fault (wall ``fault_at``) and how long after
    that tick (simulated s) the palm came to rest for good; an upper bound by at most one tick."""
    if fault_at is None:
        return None, None
    start = max((i for i, (wall, _, _) in enumerate(track) if wall <= fault_at), default=0)
    after = track[start:]
    if len(after) < 2:
        return None, None
    positions = np.array([p for _, _, p in after])
    travel = float(np.sum(np.linalg.norm(np.diff(positions, axis=0), axis=1)))
    moving = np.nonzero(np.linalg.norm(positions - positions[-1], axis=1) > REST_TOLERANCE_M)[0]
    rest_index = 0 if moving.size == 0 else min(int(moving[-1]) + 1, len(after) - 1)
    return travel, after[rest_index][1] - after[0][1]


def run_faults_bench(*, floods: int = 10_000, seed: int = 0) -> dict[str, Any]:
    """All fault figures: the flood (with and without a workspace box), a dead and a stalled control thread."""
    flood = run_flood_bench(floods=floods, seed=seed)
    flood_no_box = run_flood_bench(floods=floods, seed=seed + 1, workspace=False)
    dead = run_thread_fault_bench("raise")
    stalled = run_thread_fault_bench("block")
    return {
        "nonfinite_sent": flood["nonfinite_sent"] + flood_no_box["nonfinite_sent"],
        "rejected": flood["rejected"] + flood_no_box["rejected"],
        "reached_driver": flood["reached_driver"] + flood_no_box["reached_driver"],
        "recovered_error_mm": max(flood["recovered_error_mm"], flood_no_box["recovered_error_mm"]),
        "dead_controller_stop_ms": dead["stop_ms"],
        "dead_controller_travel_mm": dead["travel_after_fault_mm"],
        "dead_controller_rest_ms": dead["rest_after_fault_ms"],
        "stalled_controller_stop_ms": stalled["stop_ms"],
        "stalled_controller_travel_mm": stalled["travel_after_fault_mm"],
        "stalled_controller_rest_ms": stalled["rest_after_fault_ms"],
        "cruise_speed_m_s": dead["cruise_speed_m_s"],
    }

