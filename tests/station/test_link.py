"""The link on loopback, in one process: a real robot station (real ZeroMQ sockets) serving the simulated
robot in real time, real operators, and hostile clients that speak raw ZeroMQ.

The two-process tests (killing the operator process, the command line) are in
``test_two_processes.py``.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator

import numpy as np
import pytest

from typetele.control.arm_controller import ArmController
from typetele.devices.robot import HandDriver, Pose, StoppableArmDriver
from typetele.errors import TypeteleError
from typetele.station.errors import EndpointError, LinkAuthError, LinkError
from typetele.station.realtime_sim import RealtimeSim
from typetele.station.remote_robot import LinkConfig, RemoteRobot, connect_robot
from typetele.station.robot_station import RobotStation, StationConfig
from typetele.station.transport import encode, parse_endpoint
from typetele.teleop.rig import Rig

LOOPBACK = parse_endpoint("tcp://127.0.0.1:0")
Z = np.zeros(3)


@pytest.fixture(scope="module")
def sim() -> Iterator[RealtimeSim]:
    sim = RealtimeSim(None, camera=False)
    sim.start()
    yield sim
    sim.stop()


@pytest.fixture
def station(sim: RealtimeSim) -> Iterator[RobotStation]:
    assert sim.rig is not None
    station = RobotStation(sim.rig, LOOPBACK, config=StationConfig(watchdog_s=0.2)).start()
    yield station
    station.close()


def wait_for(condition, timeout: float = 5.0, step: float = 0.01) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(step)
    return condition()


def drive(robot: RemoteRobot, side: str, linear: np.ndarray, seconds: float) -> int:
    """Twists at about 100 Hz for ``seconds``; how many were sent."""
    assert robot.rig is not None
    end = time.monotonic() + seconds
    sent = 0
    while time.monotonic() < end:
        robot.rig.arms[side].send_twist(linear, Z)
        sent += 1
        time.sleep(0.01)
    return sent


def test_the_remote_rig_mirrors_the_station_rig(station: RobotStation, sim: RealtimeSim) -> None:
    with connect_robot(station.url) as robot:
        rig, local = robot.rig, sim.rig
        assert isinstance(rig, Rig) and local is not None
        assert all(isinstance(a, StoppableArmDriver) for a in rig.arms.values())
        assert all(isinstance(h, HandDriver) for h in rig.hands.values())
        assert set(rig.arms) == set(local.arms) == {"left", "right"}
        for side in ("left", "right"):
            assert rig.hands[side].joint_names == local.hands[side].joint_names
            np.testing.assert_array_equal(rig.hand_limits[side], local.hand_limits[side])
            np.testing.assert_allclose(rig.world_T_base[side].pos, local.world_T_base[side].pos)
            assert wait_for(lambda s=side: np.allclose(rig.arms[s].read_pose().pos,
                                                       local.arms[s].read_pose().pos, atol=1e-4))
            np.testing.assert_allclose(rig.hands[side].read_joints(), local.hands[side].read_joints(), atol=1e-3)
        assert rig.camera is None and rig.advance is None
        assert local.workspace and set(rig.workspace or {}) == set(local.workspace)
        for side, box in local.workspace.items():  # the station's boxes bound the operator's controllers too
            np.testing.assert_allclose(rig.workspace[side].lower, box.lower)  # type: ignore[index]
            np.testing.assert_allclose(rig.workspace[side].upper, box.upper)  # type: ignore[index]


def test_twists_move_the_arm_and_each_command_is_acknowledged(station: RobotStation, sim: RealtimeSim) -> None:
    with connect_robot(station.url) as robot:
        start = robot.rig.arms["left"].read_pose().pos  # type: ignore[union-attr]
        twists = drive(robot, "left", np.array([0.0, 0.05, 0.0]), 0.6) + drive(robot, "left", Z, 0.1)
        assert wait_for(lambda: robot.acked == robot.sent and station.commands["twist"] == twists)
        moved = robot.rig.arms["left"].read_pose().pos - start  # type: ignore[union-attr]
        stats = robot.link_stats()
    assert 0.015 < moved[1] < 0.05 and abs(moved[0]) < 0.005
    assert stats["link_drops"] == 0 and stats["link_latency_p99_ms"] is not None


def test_hand_targets_reach_the_hand(station: RobotStation, sim: RealtimeSim) -> None:
    with connect_robot(station.url) as robot:
        hand = robot.rig.hands["right"]  # type: ignore[union-attr]
        bend = [hand.joint_names.index(n) for n in ("if_pip", "if_dip")]  # curl the index finger
        start = hand.read_joints()
        target = start.copy()
        target[bend] += 0.5
        hand.command(target)
        assert wait_for(lambda: np.all(hand.read_joints()[bend] - start[bend] > 0.35), timeout=5.0), \
            hand.read_joints()[bend] - start[bend]
        hand.command(start)
        with pytest.raises(LinkError, match="finite"):
            hand.command(np.full(16, np.nan))


def test_the_arm_controller_closes_its_loop_over_the_link(station: RobotStation) -> None:
    with connect_robot(station.url) as robot:
        arm = robot.rig.arms["right"]  # type: ignore[union-attr]
        start = arm.read_pose()
        target = Pose(start.pos + np.array([0.0, 0.0, 0.03]), start.quat)
        controller = ArmController(arm)
        controller.start()
        try:
            reached = wait_for(lambda: (controller.set_target(target), np.linalg.norm(
                arm.read_pose().pos - target.pos) < 2e-3)[1], timeout=8.0, step=0.02)
        finally:
            controller.stop()
        assert reached, f"palm still {np.linalg.norm(arm.read_pose().pos - target.pos) * 1e3:.1f} mm away"


def test_malformed_frames_are_counted_and_dropped_and_the_station_goes_on(station: RobotStation, raw_client) -> None:
    raw = raw_client(station.url)
    try:
        garbage = [b"", b"TT", b"GET / HTTP/1.1\r\n\r\n", b"TT\x01Q\x00\x00\x00\x03\xc1\xc1\xc1",
                   __import__("pickle").dumps({"kind": "twist"}), b"TT\x01Q" + b"\xff" * 4 + b"x" * 32,
                   encode("state", 1, 0.0, {"sides": [], "stopped": False, "stop_reason": "", "driven": False},
                          {"pos": np.zeros((0, 3)), "quat": np.zeros((0, 4)), "twist": np.zeros((0, 6)),
                           "q": np.zeros((0, 0)), "effort": np.zeros((0, 0))})]
        for frame in garbage:
            raw.sock.send(frame)
        raw.sock.send_multipart([b"a", b"b"])
        nan_twist = bytearray(encode("twist", 5, 0.0, {"side": "left"}, {"linear": Z, "angular": Z}))
        nan_twist[-48:-40] = np.array([np.nan]).tobytes()
        raw.sock.send(bytes(nan_twist))
        assert wait_for(lambda: station.drops.total() >= len(garbage) + 2)
        dropped = station.stats()["dropped"]
        for reason in ("short", "magic", "header", "oversize", "topic", "parts", "non_finite"):
            assert dropped.get(reason, 0) >= 1, (reason, dropped)
        with connect_robot(station.url) as robot:  # still serving
            robot.rig.arms["left"].send_twist(Z, Z)  # type: ignore[union-attr]
            assert wait_for(lambda: robot.acked >= 1)
    finally:
        raw.close()


def test_commands_without_hello_move_nothing(station: RobotStation, raw_client) -> None:
    raw = raw_client(station.url)
    try:
        for _ in range(5):
            raw.send("twist", {"side": "left"}, {"linear": [0.2, 0, 0], "angular": Z})
        replies = raw.replies(0.5)
        assert replies and all(r["kind"] == "refused" and r["reason"].startswith("not_driver") for r in replies)
        assert not station.guards["left"].moving
        assert station.stats()["refused"]["not_driver"] == 5
    finally:
        raw.close()


def test_a_twist_computed_from_stale_state_stops_the_arm(station: RobotStation, raw_client) -> None:
    with connect_robot(station.url, config=LinkConfig(observer=True)) as observer:
        raw = raw_client(station.url)
        raw.send("hello", {"client": "raw", "version": 1})
        assert raw.replies(1.0, count=1)[0]["kind"] == "welcome"
        first = observer.state_seq
        end, sent = time.monotonic() + station.config.watchdog_s + 0.1, 0
        while time.monotonic() < end:  # steering on fresh state: the arm moves
            raw.send("twist", {"side": "left", "state_seq": observer.state_seq}, {"linear": [0.02, 0, 0],
                                                                                  "angular": Z})
            sent += 1
            time.sleep(0.01)
        replies = raw.replies(1.0, count=sent)
        assert len(replies) == sent and all(r["ok"] for r in replies) and station.guards["left"].moving
        raw.send("twist", {"side": "left", "state_seq": first}, {"linear": [0.02, 0, 0], "angular": Z})
        reply = raw.replies(1.0, count=1)[0]
        assert not reply["ok"] and "computed from robot state" in reply["error"]
        assert not station.guards["left"].moving and station.stale_twists == 1
        raw.send("twist", {"side": "left", "state_seq": 1}, {"linear": [0.02, 0, 0], "angular": Z})
        assert not raw.replies(1.0, count=1)[0]["ok"]  # long forgotten: as stale
        raw.send("bye")


def test_replayed_sequence_numbers_are_refused(station: RobotStation, raw_client) -> None:
    raw = raw_client(station.url)
    try:
        raw.send("hello", {"client": "raw", "version": 1})
        assert raw.replies(1.0, count=1)[0]["kind"] == "welcome"
        raw.send("heartbeat", seq=10)
        raw.send("twist", {"side": "left"}, {"linear": [0.01, 0, 0], "angular": Z}, seq=10)
        kinds = [r["kind"] for r in raw.replies(1.0, count=2)]
        assert kinds == ["ack", "refused"]
        assert station.stats()["refused"]["sequence"] == 1
        raw.send("bye", seq=11)
    finally:
        raw.close()


def test_one_operator_at_a_time_and_takeover_after_link_loss(sim: RealtimeSim, raw_client) -> None:
    assert sim.rig is not None
    with RobotStation(sim.rig, LOOPBACK, config=StationConfig(watchdog_s=1.0)) as station:
        raw = raw_client(station.url)  # holds the link, then goes silent as a dead process would
        try:
            raw.send("hello", {"client": "first", "version": 1})
            assert raw.replies(1.0, count=1)[0]["kind"] == "welcome"
            with pytest.raises(LinkError, match="busy: the operator 'first' holds the link"):
                connect_robot(station.url)
            assert wait_for(lambda: station.stats()["link_losses"], timeout=3.0)
            with connect_robot(station.url) as robot:
                assert robot.status()["driven"]
        finally:
            raw.close()


def test_an_observer_reads_the_streams_and_commands_nothing(station: RobotStation) -> None:
    with connect_robot(station.url) as operator, \
            connect_robot(station.url, config=LinkConfig(observer=True)) as observer:
        assert observer.rig.arms["left"].read_pose() is not None  # type: ignore[union-attr]
        with pytest.raises(LinkError, match="observer"):
            observer.rig.arms["left"].send_twist(Z, Z)  # type: ignore[union-attr]
        assert operator.status()["driven"]


def test_heartbeats_alone_do_not_keep_an_arm_moving(station: RobotStation) -> None:
    with connect_robot(station.url) as robot:
        drive(robot, "right", np.array([0.0, 0.0, -0.03]), 0.3)
        assert station.guards["right"].moving
        # the operator's control thread "dies": heartbeats go on, twists stop
        assert wait_for(lambda: not station.guards["right"].moving, timeout=1.0)
        assert station.arm_timeouts == 1 and not station.stats()["link_losses"]
        assert robot.status() == {"stopped": False, "stop_reason": "", "driven": True}


def test_emergency_stop_latches_until_resume(station: RobotStation) -> None:
    with connect_robot(station.url) as robot:
        arm = robot.rig.arms["left"]  # type: ignore[union-attr]
        robot.emergency_stop("test")
        assert wait_for(lambda: robot.status()["stopped"])
        assert "test" in robot.status()["stop_reason"]
        arm.send_twist(np.array([0.05, 0, 0]), Z)
        assert wait_for(lambda: robot.errors == 1)
        assert "resume" in (robot.last_error or "") and not station.guards["left"].moving
        robot.resume()
        assert wait_for(lambda: not robot.status()["stopped"])
        arm.send_twist(np.array([0.05, 0, 0]), Z)
        assert wait_for(lambda: station.guards["left"].moving)
        arm.stop()  # StoppableArmDriver: halt at once
        assert wait_for(lambda: not station.guards["left"].moving)


def test_a_station_that_goes_away_makes_reads_fail(sim: RealtimeSim) -> None:
    assert sim.rig is not None
    station = RobotStation(sim.rig, LOOPBACK).start()
    robot = connect_robot(station.url, config=LinkConfig(stale_s=0.2))
    try:
        robot.rig.arms["left"].read_pose()  # type: ignore[union-attr]
        station.close()
        with pytest.raises(LinkError, match="no robot state"):
            wait_for(lambda: robot.rig.arms["left"].read_pose() is None, timeout=1.0)  # type: ignore[union-attr]
    finally:
        robot.close()
        station.close()


def test_the_operators_arm_controller_halts_when_the_station_goes_away(sim: RealtimeSim) -> None:
    assert sim.rig is not None
    station = RobotStation(sim.rig, LOOPBACK).start()
    robot = connect_robot(station.url, config=LinkConfig(stale_s=0.2))
    try:
        arm = robot.rig.arms["left"]  # type: ignore[union-attr]
        controller = ArmController(arm)
        controller.set_target(arm.read_pose())
        controller.start()
        station.close()
        assert wait_for(lambda: controller.fault is not None, timeout=3.0)
        assert "no robot state from the robot station" in (controller.fault or "")
        assert controller.estop.engaged
        with pytest.raises(TypeteleError, match="control thread failed"):
            controller.stop()
    finally:
        robot.close()
        station.close()


def test_no_station_is_a_clear_error() -> None:
    with pytest.raises(LinkError, match=r"no robot station answered at tcp://127\.0\.0\.1:9 "):
        connect_robot("tcp://127.0.0.1:9", config=LinkConfig(connect_timeout_s=0.3))


def test_the_token_is_checked_by_the_handshake(sim: RealtimeSim, raw_client) -> None:
    assert sim.rig is not None
    token = "correct-horse-battery"
    with RobotStation(sim.rig, LOOPBACK, token=token) as station:
        with pytest.raises(LinkAuthError, match="refused the token"):
            connect_robot(station.url, token="wrong-token-123")
        with pytest.raises(LinkAuthError, match="needs a token"):
            connect_robot(station.url, token=None)
        with connect_robot(station.url, token=token) as robot:
            assert robot.rig.arms["left"].read_pose() is not None  # type: ignore[union-attr]
        raw = raw_client(station.url)  # no credentials at all: nothing gets through
        try:
            raw.send("hello", {"client": "intruder", "version": 1})
            assert raw.replies(0.5) == []
        finally:
            raw.close()
        assert station.stats()["commands"].get("hello") == 1


def test_a_client_that_knows_the_stations_public_key_but_not_the_token_is_refused(sim: RealtimeSim) -> None:
    """Public keys are not secrets: the station admits only the operator key made of the token (ZAP)."""
    import zmq

    from typetele.station.auth import link_keys

    assert sim.rig is not None
    with RobotStation(sim.rig, LOOPBACK, token="correct-horse-battery") as station:
        context = zmq.Context()
        sock = context.socket(zmq.DEALER)
        sock.linger = 0
        public, secret = zmq.curve_keypair()
        sock.curve_serverkey = link_keys("correct-horse-battery").station_public
        sock.curve_publickey, sock.curve_secretkey = public, secret
        try:
            sock.connect(station.url)
            sock.send(encode("hello", 1, time.time(), {"client": "intruder", "version": 1}))
            assert not sock.poll(500), "no answer to a stranger's key"
            assert station.stats()["auth_refused"] >= 1
            assert station.stats()["commands"].get("hello") is None
        finally:
            sock.close(0)
            context.term()


class _Relay:
    """A TCP relay that keeps every byte it forwards (both ways): what someone on the wire would see."""

    def __init__(self, target_port: int) -> None:
        import socket
        import threading

        self.seen = bytearray()
        self._lock = threading.Lock()
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.port = self.listener.getsockname()[1]
        self._target = target_port
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        import socket
        import threading

        while True:
            try:
                client, _ = self.listener.accept()
            except OSError:
                return
            upstream = socket.create_connection(("127.0.0.1", self._target))
            for a, b in ((client, upstream), (upstream, client)):
                threading.Thread(target=self._pump, args=(a, b), daemon=True).start()

    def _pump(self, source, sink) -> None:
        try:
            while data := source.recv(65536):
                with self._lock:
                    self.seen += data
                sink.sendall(data)
        except OSError:
            pass
        finally:
            for sock in (source, sink):
                with contextlib.suppress(OSError):
                    sock.close()

    def close(self) -> None:
        self.listener.close()


@pytest.mark.parametrize("token", [None, "correct-horse-battery"])
def test_with_a_token_nothing_readable_crosses_the_wire(sim: RealtimeSim, token: str | None) -> None:
    """Commands through a recording relay: in the clear without a token (the check can fail), ciphertext with one."""
    from typetele.station.transport import parse_endpoint as endpoint_of

    assert sim.rig is not None
    with RobotStation(sim.rig, LOOPBACK, token=token) as station:
        relay = _Relay(endpoint_of(station.url).port)
        try:
            with connect_robot(f"tcp://127.0.0.1:{relay.port}", token=token,
                               config=LinkConfig(client="wiretap-test-client")) as robot:
                arm = robot.rig.arms["left"]
                for _ in range(5):
                    arm.send_twist(np.array([0.01, 0.0, 0.0]), np.zeros(3))  # type: ignore[union-attr]
                    time.sleep(0.01)
                arm.send_twist(np.zeros(3), np.zeros(3))  # type: ignore[union-attr]
        finally:
            relay.close()
        seen = bytes(relay.seen)
    assert len(seen) > 500, "the relay carried the link"
    readable = [word for word in (b"wiretap-test-client", b"hello", b"twist") if word in seen]
    if token is None:
        assert readable == [b"wiretap-test-client", b"hello", b"twist"]
    else:
        assert readable == [] and token.encode() not in seen and b"CURVE" in seen


def test_a_token_to_a_station_without_one_is_a_clear_error(station: RobotStation) -> None:
    with pytest.raises(LinkAuthError, match="takes no token"):
        connect_robot(station.url, token="some-token-123", config=LinkConfig(connect_timeout_s=2.0))


def test_a_port_in_use_is_a_clear_error(station: RobotStation, sim: RealtimeSim) -> None:
    assert sim.rig is not None
    with pytest.raises(EndpointError, match=f"cannot listen on tcp://127.0.0.1:{station.router_port}"):
        RobotStation(sim.rig, parse_endpoint(station.url)).start()


@pytest.mark.parametrize("url", ["tcp://0.0.0.0:0", "tcp://*:0"])
def test_listening_beyond_loopback_needs_a_token(sim: RealtimeSim, url: str) -> None:
    assert sim.rig is not None
    with pytest.raises(EndpointError, match="without authentication"):
        RobotStation(sim.rig, parse_endpoint(url))
    with pytest.raises(EndpointError, match="at least 8"):
        RobotStation(sim.rig, parse_endpoint(url), token="short")


@pytest.mark.slow
def test_the_camera_streams_frames() -> None:
    sim = RealtimeSim(None, camera=True, width=80, height=60, camera_hz=10.0)
    rig = sim.start()
    try:
        with RobotStation(rig, LOOPBACK) as station, connect_robot(station.url) as robot:
            camera = robot.rig.camera  # type: ignore[union-attr]
            assert camera is not None and camera.intrinsics == rig.camera.intrinsics  # type: ignore[union-attr]
            assert wait_for(lambda: camera.read() is not None, timeout=10.0)
            frame = camera.read()
            assert frame.rgb.shape == (60, 80, 3) and frame.depth.shape == (60, 80)
            assert frame.rgb.dtype == np.uint8 and (frame.depth > 0).mean() > 0.5
            assert len(frame.point_cloud()) > 0
    finally:
        sim.stop()
