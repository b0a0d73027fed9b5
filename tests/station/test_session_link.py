"""A real teleoperation :class:`Session` on the operator's side of the link, unchanged: its rig is a
:class:`RemoteRobot`'s, its recorder the station's. The station serves the simulated robot in real time
with its camera, and records beside it.

The glove and the wrist input are test inputs (a hand flexing on the wall clock, a
wrist target held 3 cm above the start): no glove or headset can run here.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from typetele.devices.hand_input import HandFrame
from typetele.devices.robot import Pose
from typetele.devices.synthetic_hand import SyntheticHand
from typetele.devices.wrist_input import WristFrame
from typetele.library import TypeLibrary
from typetele.mapping.calibration import Calibration, HandCalibration
from typetele.record import DatasetReader
from typetele.retrieval.plan import build_plan
from typetele.station.errors import LinkError
from typetele.station.realtime_sim import RealtimeSim
from typetele.station.remote_robot import connect_robot
from typetele.station.robot_station import RobotStation, StationConfig
from typetele.station.transport import parse_endpoint
from typetele.teleop.session import Session, SessionConfig, type_mappers

SIDES = ("left", "right")
pytestmark = pytest.mark.slow


class FlexingGlove:
    def __init__(self, hands: dict[str, SyntheticHand]) -> None:
        self.hands = hands

    def start(self) -> None: ...

    def stop(self) -> None: ...

    def latest(self) -> HandFrame:
        t = time.monotonic()
        flexion = 0.5 + 0.4 * np.sin(2.0 * t)
        return HandFrame.from_hands(t, left=self.hands["left"].fingertips(flexion),
                                    right=self.hands["right"].fingertips(flexion))


class HeldWrists:
    def __init__(self, targets: dict[str, Pose]) -> None:
        self.targets = targets

    def start(self) -> None: ...

    def stop(self) -> None: ...

    def latest(self) -> WristFrame:
        return WristFrame(left=self.targets["left"], right=self.targets["right"], timestamp=time.monotonic())


class Settled:
    """True once ``after_s`` has passed and both palms have stayed within 1 cm of their targets for ``hold_s``."""

    def __init__(self, rig, targets: dict[str, Pose], *, after_s: float, hold_s: float) -> None:
        self.rig, self.targets, self.hold_s = rig, targets, hold_s
        self.earliest = time.monotonic() + after_s
        self.near_since: float | None = None

    def __call__(self, _session: object) -> bool:
        now = time.monotonic()
        near = all(np.linalg.norm(self.rig.world_T_palm(s).pos - self.targets[s].pos) < 0.01 for s in SIDES)
        self.near_since = (self.near_since or now) if near else None
        return now >= self.earliest and self.near_since is not None and now - self.near_since >= self.hold_s


@pytest.fixture(scope="module")
def sim() -> Iterator[RealtimeSim]:
    sim = RealtimeSim(None, camera=True, width=80, height=60, camera_hz=10.0)
    sim.start()
    yield sim
    sim.stop()


def test_a_session_drives_the_robot_station_and_records_beside_it(tmp_path: Path, sim: RealtimeSim) -> None:
    library = TypeLibrary.load()
    hands = {s: SyntheticHand(side=s, seed=i) for i, s in enumerate(SIDES)}
    calibration = Calibration(operator="tester", hands={
        s: HandCalibration(stretch=h.fingertips(0.0), contract=h.fingertips(1.0)) for s, h in hands.items()})
    plan = build_plan("hold the ball", "test", [("hold the ball", None, "power_sphere_grasp")], library)
    assert sim.rig is not None
    # both ends in one process share one interpreter lock here (on two machines they do not): switch often,
    # and give the watchdog room for a busy test machine
    switch = sys.getswitchinterval()
    sys.setswitchinterval(0.0005)
    station = RobotStation(sim.rig, parse_endpoint("tcp://127.0.0.1:0"),
                           config=StationConfig(record_fps=5.0, watchdog_s=0.5), record_dir=tmp_path).start()
    try:
        with connect_robot(station.url) as robot:
            rig = robot.rig
            assert rig is not None
            start = {s: rig.world_T_palm(s) for s in SIDES}
            targets = {s: Pose(p.pos + np.array([0.0, 0.0, 0.03]), p.quat) for s, p in start.items()}
            session = Session(SessionConfig(rate_hz=50.0, record_fps=5.0), rig=rig, hand_input=FlexingGlove(hands),
                              wrist_input=HeldWrists(targets), plan=plan, library=library,
                              mappers=type_mappers(library, calibration, clock=time.perf_counter),
                              recorder=robot.recorder)
            session.start()
            try:
                session.start_recording()
                # at least 2.5 s of recording; on a loaded machine the pose the operator sees lags and the
                # palms overshoot before they settle, so go on (up to 15 s) until both have stayed near
                # their targets for half a second
                session.run(duration_s=15.0, until=Settled(rig, targets, after_s=2.5, hold_s=0.5))
                index = session.stop_recording()
            finally:
                session.stop()
            reached = {s: float(np.linalg.norm(rig.world_T_palm(s).pos - targets[s].pos)) for s in SIDES}
            stats = robot.link_stats()
            station_stats = station.stats()
    finally:
        station.close()
        sys.setswitchinterval(switch)
    assert index == 0
    assert not station_stats["link_losses"] and not station_stats["dropped"], station_stats
    assert all(d < 0.01 for d in reached.values()), reached  # both palms went up to their targets
    assert stats["link_latency_p99_ms"] is not None and stats["link_acked"] > 100
    episode = DatasetReader(tmp_path / "dataset.zarr").episode(0)
    assert len(episode) >= 5
    assert {right for _, right in episode.types()[1:]} == {"power_sphere_grasp"}
    action = episode.array("action")
    assert np.ptp(action[1:, 28:44], axis=0).max() > 0.05  # the right hand's commanded joints flexed
    assert episode.array("img").shape[1:3] == (60, 80)


def test_an_episode_open_when_the_operator_vanishes_is_committed(tmp_path: Path, sim: RealtimeSim,
                                                                 raw_client) -> None:
    assert sim.rig is not None
    with RobotStation(sim.rig, parse_endpoint("tcp://127.0.0.1:0"),
                      config=StationConfig(record_fps=10.0, watchdog_s=0.5), record_dir=tmp_path) as station:
        raw = raw_client(station.url)  # an operator that starts an episode, then dies without a word
        try:
            raw.send("hello", {"client": "doomed", "version": 1})
            raw.send("record", {"action": "start"})
            for _ in range(20):
                raw.send("annotate", {"types": [None, "tip_pinch"]}, {"action": np.zeros(44, np.float32)})
                time.sleep(0.05)
            replies = raw.replies(1.0, count=22)
            reports = [r for r in replies if r["kind"] == "report"]  # answered off the link thread: any order
            assert replies[0]["kind"] == "welcome" and len(reports) == 1 and reports[0]["stats"]["recording"]
            assert all(r["ok"] for r in replies if r["kind"] == "ack")
            deadline = time.monotonic() + 5.0
            while station.stats()["recording"]["recording"] and time.monotonic() < deadline:
                time.sleep(0.05)
            status = station.stats()
        finally:
            raw.close()
    assert len(status["link_losses"]) == 1 and status["recording"]["episodes"] == 1
    episode = DatasetReader(tmp_path / "dataset.zarr").episode(0)
    assert len(episode) >= 1 and episode.types()[-1] == (None, "tip_pinch")


def test_recording_at_a_station_that_does_not_record_is_refused(sim: RealtimeSim) -> None:
    assert sim.rig is not None
    with RobotStation(sim.rig, parse_endpoint("tcp://127.0.0.1:0")) as station, \
            connect_robot(station.url) as robot, pytest.raises(LinkError, match="does not record: start it with"):
        robot.request("record", {"action": "start"})
