"""The Quest 3 WebXR wrist input end to end on loopback: a real WebSocket client, the served page.

Then who may connect (origin, token, bind, one driver) and what a hostile client can send
(huge and non-finite numbers, extreme positions, jumps), each over a real connection.
"""

from __future__ import annotations

import json
import socket
import time
import urllib.request

import numpy as np
import pytest
from websockets.sync.client import connect

from typetele.control.rotations import quat_from_rotvec, quat_mul
from typetele.devices.errors import DeviceError
from typetele.devices.quest import (
    AUTH_TIMEOUT_S,
    MAX_FRAME_BYTES,
    PROTOCOL_VERSION,
    WORLD_R_XR,
    QuestConfig,
    QuestWristInput,
    make_message,
    parse_message,
    xr_to_world,
)
from typetele.devices.robot import Pose

IDENTITY_XYZW = [0.0, 0.0, 0.0, 1.0]


def _wait(predicate, timeout: float = 5.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError("condition not reached")
        time.sleep(0.005)


@pytest.fixture
def quest():
    source = QuestWristInput(QuestConfig(port=0, clutch=False))
    source.start()
    yield source
    source.stop()


def test_xr_frame_becomes_the_z_up_world_frame() -> None:
    assert np.isclose(np.linalg.det(WORLD_R_XR), 1.0)
    # 1 m forward in WebXR is -z; up is +y; right is +x
    np.testing.assert_allclose(xr_to_world([0, 0, -1], IDENTITY_XYZW).pos, [1, 0, 0])
    np.testing.assert_allclose(xr_to_world([0, 1, 0], IDENTITY_XYZW).pos, [0, 0, 1])
    np.testing.assert_allclose(xr_to_world([1, 0, 0], IDENTITY_XYZW).pos, [0, -1, 0])
    assert np.allclose(abs(xr_to_world([0, 0, 0], IDENTITY_XYZW).quat[0]), 1.0)
    # a yaw to the left in XR (about +y) is a yaw to the left about world +z
    s = np.sin(0.25)
    pose = xr_to_world([0, 0, 0], [0.0, s, 0.0, np.cos(0.25)])
    np.testing.assert_allclose(pose.quat, [np.cos(0.25), 0, 0, s], atol=1e-9)


def test_parse_rejects_and_classifies() -> None:
    good = make_message({"right": ([0.1, 1.2, -0.3], IDENTITY_XYZW, {"grip": 1.0})})
    poses, buttons, _ = parse_message(json.dumps(good))
    assert poses["left"] is None and buttons["right"].grip == 1.0
    np.testing.assert_allclose(poses["right"].pos, [0.3, -0.1, 1.2])
    from typetele.devices.quest import MessageError

    for text, foreign in [
        ("{not json", False),
        (json.dumps({"hello": 1}), True),
        (json.dumps({**good, "version": PROTOCOL_VERSION + 1}), True),
        (json.dumps({**good, "type": "chat"}), True),
        (json.dumps(make_message({"left": ([0, 0], IDENTITY_XYZW, {})})), False),
        (json.dumps(make_message({"left": ([0, 0, 0], [0, 0, 0, 2], {})})), False),
        (json.dumps(make_message({"left": ([0, 0, 0], IDENTITY_XYZW, {"grip": 3})})), False),
        (json.dumps(make_message({"left": ([0, 0, 0], IDENTITY_XYZW, {})})).replace("0.0", "NaN", 1), False),
    ]:
        with pytest.raises(MessageError) as err:
            parse_message(text)
        assert err.value.foreign == foreign, text


def test_page_and_protocol_are_served(quest: QuestWristInput) -> None:
    base = f"http://127.0.0.1:{quest.port}"
    with urllib.request.urlopen(base + "/") as page:
        html = page.read().decode()
        assert page.headers["Content-Type"].startswith("text/html")
    assert "app.js" in html and "Enter VR" in html
    with urllib.request.urlopen(base + "/app.js") as script:
        js = script.read().decode()
    assert "navigator.xr" in js and "gripSpace" in js and "immersive-vr" in js
    with urllib.request.urlopen(base + "/protocol.json") as proto:
        assert json.loads(proto.read())["version"] == PROTOCOL_VERSION
    with pytest.raises(urllib.error.HTTPError) as err:
        urllib.request.urlopen(base + "/secret")
    assert err.value.code == 404


def test_stream_end_to_end_with_malformed_and_foreign_messages(quest: QuestWristInput) -> None:
    assert quest.latest() is None and quest.status().stale
    with connect(quest.ws_url) as ws:
        ws.send(json.dumps({"type": "hello", "version": PROTOCOL_VERSION}))
        ws.send("garbage{")
        ws.send(b"\x00\x01binary")
        ws.send(json.dumps({"type": "xr_frame", "version": 99}))
        ws.send(json.dumps(make_message({"left": ([0, 0, 0], [1, 1, 1, 1], {})})))  # not unit
        ws.send(json.dumps(make_message({
            "left": ([-0.2, 1.0, -0.4], IDENTITY_XYZW, {"trigger": 0.3, "grip": 0.0, "a": True}),
            "right": ([0.2, 1.1, -0.5], IDENTITY_XYZW, {"grip": 1.0, "thumbstick": [0.5, -0.5]}),
        }, t=12.5, seq=1)))
        _wait(lambda: quest.status().frames == 1 and quest.status().malformed == 3)
        assert quest.status().clients == 1
    status = quest.status()
    assert (status.frames, status.malformed, status.foreign) == (1, 3, 1)
    frame = quest.latest()
    assert frame is not None and not frame.stale
    np.testing.assert_allclose(frame.left.pos, [0.4, 0.2, 1.0])
    np.testing.assert_allclose(frame.right.pos, [0.5, -0.2, 1.1])
    assert frame.buttons["left"].a and frame.buttons["left"].trigger == pytest.approx(0.3)
    assert frame.buttons["right"].thumbstick == (0.5, -0.5)
    _wait(lambda: quest.status().clients == 0)


def test_oversized_messages_are_dropped_and_only_a_huge_one_closes(quest: QuestWristInput) -> None:
    from websockets.exceptions import ConnectionClosed

    with connect(quest.ws_url) as ws:
        ws.send("x" * 100_000)  # over MAX_MESSAGE_BYTES: counted and dropped, the connection stays
        ws.send(json.dumps(make_message({"left": ([0, 1, 0], IDENTITY_XYZW, {})})))
        _wait(lambda: quest.status().frames == 1)
        assert quest.counters["oversized"] == 1 and quest.status().malformed == 1
        ws.send("x" * (MAX_FRAME_BYTES + 1))  # over the WebSocket limit: only this client is closed (1009)
        with pytest.raises(ConnectionClosed):
            ws.recv(timeout=5)
    _wait(lambda: quest.counters["oversized"] == 2)
    with connect(quest.ws_url) as ws:  # the server still serves
        ws.send(json.dumps(make_message({"left": ([0, 1, 0], IDENTITY_XYZW, {})})))
        _wait(lambda: quest.status().frames == 2)


def test_stale_after_timeout_on_an_injected_clock() -> None:
    now = [0.0]
    source = QuestWristInput(QuestConfig(port=0, stale_after_s=0.2), clock=lambda: now[0])
    source.handle_text(json.dumps(make_message({"left": ([0, 1, 0], IDENTITY_XYZW, {})})))
    assert not source.latest().stale
    now[0] = 0.5
    assert source.latest().stale and source.status().stale


def test_clutch_moves_relative_to_grip_press_and_holds_on_release() -> None:
    home = {"left": Pose([0.4, 0.3, 1.0], [1, 0, 0, 0]), "right": Pose([0.4, -0.3, 1.0], [1, 0, 0, 0])}
    now = [0.0]
    source = QuestWristInput(QuestConfig(port=0), home=home, clock=lambda: now[0])

    def send(pos_xr, grip: float, quat=IDENTITY_XYZW) -> Pose:
        now[0] += 0.5  # each move takes half a second: a plausible hand speed
        source.handle_text(json.dumps(make_message({"right": (pos_xr, quat, {"grip": grip})})))
        return source.latest().right

    # moving without grip: the target stays home
    np.testing.assert_allclose(send([0.0, 1.0, 0.0], 0.0).pos, home["right"].pos)
    np.testing.assert_allclose(send([0.5, 1.5, 0.5], 0.0).pos, home["right"].pos)
    # grip engages where the controller is now; 0.1 m forward (XR -z) moves the target 0.1 m along +x
    send([0.5, 1.5, 0.5], 1.0)
    np.testing.assert_allclose(send([0.5, 1.5, 0.4], 1.0).pos, [0.5, -0.3, 1.0], atol=1e-9)
    # release, move back, the target holds; re-engage and move up 0.2 m: it ratchets from where it was
    np.testing.assert_allclose(send([0.0, 1.0, 0.0], 0.0).pos, [0.5, -0.3, 1.0], atol=1e-9)
    send([0.0, 1.0, 0.0], 0.9)
    target = send([0.0, 1.2, 0.0], 0.45, quat=[0.0, np.sin(0.2), 0.0, np.cos(0.2)])  # 0.45: hysteresis holds
    np.testing.assert_allclose(target.pos, [0.5, -0.3, 1.2], atol=1e-9)
    expected = quat_mul(quat_from_rotvec([0, 0, 0.4]), home["right"].quat)  # XR yaw 0.4 rad -> world yaw
    assert abs(abs(float(target.quat @ expected)) - 1.0) < 1e-9
    assert source.latest().left.pos.tolist() == home["left"].pos.tolist()  # an untracked hand holds


def test_port_in_use_is_a_clear_error(quest: QuestWristInput) -> None:
    other = QuestWristInput(QuestConfig(port=quest.port))
    with pytest.raises(DeviceError, match="could not listen"):
        other.start()


# ---------------------------------------------------------------- who may connect
def _frame(pos_xr=(0.0, 1.0, -0.3), grip: float = 0.0, side: str = "right", quat=IDENTITY_XYZW) -> str:
    return json.dumps(make_message({side: (list(pos_xr), list(quat), {"grip": grip})}))


def _refused(url: str, **kwargs) -> int:
    """The HTTP status a refused handshake got (403), or the close code when it was refused after it."""
    from websockets.exceptions import ConnectionClosed, InvalidStatus

    try:
        with connect(url, open_timeout=5, **kwargs) as ws:
            ws.send(_frame())
            ws.recv(timeout=AUTH_TIMEOUT_S + 5)
    except InvalidStatus as exc:
        return exc.response.status_code
    except ConnectionClosed as exc:
        assert exc.rcvd is not None and exc.rcvd.reason, "a refusal names its reason"
        return exc.rcvd.code
    raise AssertionError("the connection was not refused")


def test_url_carries_a_per_session_token_and_the_page_is_served_at_it(quest: QuestWristInput) -> None:
    other = QuestWristInput(QuestConfig(port=0))
    assert quest.token and other.token and quest.token != other.token and len(quest.token) >= 16
    assert quest.url == f"http://127.0.0.1:{quest.port}/?token={quest.token}"
    assert quest.ws_url == f"ws://127.0.0.1:{quest.port}/ws?token={quest.token}"
    with urllib.request.urlopen(quest.url) as page:
        assert "app.js" in page.read().decode()
    with urllib.request.urlopen(f"http://127.0.0.1:{quest.port}/protocol.json") as proto:
        assert json.loads(proto.read())["token_param"] == "token"
    fixed = QuestWristInput(QuestConfig(port=0), token="scripted-token")
    assert fixed.token == "scripted-token" and fixed.url.endswith("/?token=scripted-token")
    assert QuestWristInput(QuestConfig(port=0, token="from-config")).token == "from-config"


def test_a_foreign_origin_is_refused_and_the_pages_own_is_admitted(quest: QuestWristInput) -> None:
    for origin in ("http://evil.example", f"http://evil.example:{quest.port}", "http://127.0.0.1:1",
                   f"https://127.0.0.1:{quest.port}", "null"):
        assert _refused(quest.ws_url, origin=origin) == 403, origin
    assert quest.counters["refused_origin"] == 5
    # DNS rebinding: a foreign name that resolves here (a socket to this server) is not a loopback Host
    for uri in (f"ws://evil.example:{quest.port}/ws?token={quest.token}", quest.ws_url):
        with socket.create_connection(("127.0.0.1", quest.port)) as sock:
            assert _refused(uri, sock=sock, origin=f"http://evil.example:{quest.port}") == 403
    assert quest.counters["refused_origin"] == 7
    for origin in (f"http://127.0.0.1:{quest.port}", f"http://localhost:{quest.port}"):
        with connect(quest.ws_url, origin=origin) as ws:
            ws.send(_frame())
            _wait(lambda: quest.status().clients == 1)
        _wait(lambda: quest.status().clients == 0)
    assert quest.status().frames == 2 and quest.counters["connections"] == 2


def test_every_connection_needs_the_session_token(quest: QuestWristInput) -> None:
    base = f"ws://127.0.0.1:{quest.port}/ws"
    assert _refused(base + "?token=wrong") == 403  # a wrong token in the URL: refused at the handshake
    assert _refused(base + "?token=") == 403
    assert _refused(base) == 1008  # none at all: the first message must be a hello with the token
    with connect(base) as ws:  # a wrong one in the hello
        ws.send(json.dumps({"type": "hello", "version": PROTOCOL_VERSION, "token": "wrong"}))
        with pytest.raises(Exception, match="1008"):
            ws.send(_frame())  # the server may have closed already (then this send raises), else the recv does
            ws.recv(timeout=5)
    assert quest.counters["refused_token"] == 4 and quest.status().frames == 0
    with connect(base) as ws:  # the right one in the hello admits, as the token in the URL does
        ws.send(json.dumps({"type": "hello", "version": PROTOCOL_VERSION, "token": quest.token}))
        ws.send(_frame())
        _wait(lambda: quest.status().frames == 1)
    assert quest.counters["connections"] == 1


def test_a_non_loopback_bind_without_a_token_is_refused() -> None:
    from typetele.devices.quest_access import QuestAccessError
    from typetele.errors import TypeteleError

    for host in ("0.0.0.0", "", "192.168.1.20"):
        source = QuestWristInput(QuestConfig(host=host, port=0))
        assert source.token is None
        with pytest.raises(QuestAccessError, match="without a token") as err:
            source.start()
        assert isinstance(err.value, TypeteleError) and source.port is None
    lan = QuestWristInput(QuestConfig(host="0.0.0.0", port=0, token="lan-secret"))
    lan.start()
    try:
        assert _refused(f"ws://127.0.0.1:{lan.port}/ws") == 1008
        with connect(f"ws://127.0.0.1:{lan.port}/ws?token=lan-secret", origin=f"http://127.0.0.1:{lan.port}") as ws:
            ws.send(_frame())
            _wait(lambda: lan.status().frames == 1)
    finally:
        lan.stop()


def test_one_client_drives_at_a_time(quest: QuestWristInput) -> None:
    with connect(quest.ws_url) as first:
        first.send(_frame((0.0, 1.0, -0.3)))
        _wait(lambda: quest.status().frames == 1)
        assert _refused(quest.ws_url) == 403  # the second is refused while the first drives
        with connect(f"ws://127.0.0.1:{quest.port}/ws") as late:  # also when its token comes in a hello
            late.send(json.dumps({"type": "hello", "version": PROTOCOL_VERSION, "token": quest.token}))
            with pytest.raises(Exception, match="1008"):  # the refusal may already close the frame's send
                late.send(_frame((0.0, 1.0, 0.5)))
                late.recv(timeout=5)
        first.send(_frame((0.0, 1.0, -0.31)))
        _wait(lambda: quest.status().frames == 2)
        assert quest.counters["refused_busy"] == 2 and quest.status().clients == 1
        np.testing.assert_allclose(quest.latest().right.pos, [0.31, 0.0, 1.0])  # only the first one drove
    with connect(quest.ws_url) as second:  # the first is gone: the next one may drive
        second.send(_frame((0.0, 1.0, -0.32)))
        _wait(lambda: quest.status().frames == 3)
    assert quest.counters["connections"] == 2


def test_the_page_presents_its_token(quest: QuestWristInput, tmp_path) -> None:
    """The served app.js in Node (its own fetch and WebSocket), against the real server.

    A browser cannot run here: ``location``, ``document`` and ``navigator`` are stand-ins (the page's URL,
    an element that records its text, no WebXR), which is all the page reads before it connects.
    """
    import shutil
    import subprocess

    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed")
    with urllib.request.urlopen(f"http://127.0.0.1:{quest.port}/app.js") as script:
        (tmp_path / "app.js").write_bytes(script.read())
    harness = tmp_path / "harness.js"
    harness.write_text("""
const [url, app] = process.argv.slice(2);
globalThis.location = new URL(url);
const el = { textContent: "" };
globalThis.document = { getElementById: () => el };
globalThis.navigator = { userAgent: "node" };
const realFetch = globalThis.fetch;
globalThis.fetch = (u) => realFetch(new URL(u, location.href));
require(app);
setTimeout(() => { console.log(el.textContent); process.exit(0); }, 1500);
""")

    def node_flags() -> list[str] | None:
        for flags in ([], ["--experimental-websocket"]):
            probe = subprocess.run([node, *flags, "-e", "console.log(typeof WebSocket)"], capture_output=True,
                                   text=True, timeout=30)
            if probe.stdout.strip() == "function":
                return flags
        return None

    flags = node_flags()
    if flags is None:
        pytest.skip("this node has no WebSocket")

    def run(url: str) -> str:
        done = subprocess.run([node, *flags, str(harness), url, str(tmp_path / "app.js")],
                              capture_output=True, text=True, timeout=30)
        return done.stdout + done.stderr

    assert "no session token" in run(f"http://127.0.0.1:{quest.port}/")
    assert quest.counters["connections"] == 0
    run(quest.url)
    assert quest.counters["connections"] == 1 and quest.counters["hello"] == 1
    assert quest.counters["refused_token"] == 0


# ---------------------------------------------------------------- what a hostile client sends
def _with(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new, 1)


HOSTILE = {  # counter kind -> messages a client may send; each is counted and dropped
    "huge_number": [
        _with(_frame(), "1.0", "1" + "0" * 400),  # an integer of hundreds of digits in a position
        _with(_frame(), '"seq": 0', '"seq": ' + "9" * 5000),  # over Python's int-from-string limit
        _with(_frame(), '"t": 0.0', '"t": -' + "7" * 320),
        _with(_frame(), '"version": 1', '"version": ' + "1" * 400),
    ],
    "non_finite": [
        _with(_frame(), "1.0", "1e400"),
        _with(_frame(), "1.0", "NaN"),
        _with(_frame(), "1.0", "-Infinity"),
        _with(_frame(), '"t": 0.0', '"t": Infinity'),
        _with(_frame(), '"version": 1', '"version": NaN'),
    ],
    "out_of_range": [
        _frame((0.0, 1.0, -1.7e308), grip=1.0),  # finite, but no hand is 1.7e308 m away
        _frame((0.0, 1.0, 1.7e308), grip=1.0),
        _frame((11.0, 1.0, 0.0)),
        _frame(quat=[0.0, 0.0, 0.0, 0.5]),
        _frame(quat=[1e300, 0.0, 0.0, 1.0]),
        _with(_frame(grip=1.0), '"grip": 1.0', '"grip": 1e300'),
        _with(_frame(), '"grip": 0.0', '"grip": 0.0, "thumbstick": [5, 0]'),
    ],
    "malformed": [
        "[" * 5000 + "]" * 5000,  # nested deeper than the parser recurses
        '{"type": "xr_frame", "version": 1, "hands": {"left": {"pos": [0, 1]}}}',
        _with(_frame(), '"grip": 0.0', '"grip": 0.0, "a": [1]'),
        _with(_frame(), '"right": {', '"right": {"pos": "here", "ignored": {'),
        '{"type": "xr_frame", "version": 1, "hands": []}',
        "\\ud800",
        "",
    ],
    "foreign": ['{"type": "xr_frame", "version": true}', "[1, 2, 3]", '"just a string"'],
    "oversized": ["[" * 20_000],
}


def test_hostile_messages_are_counted_and_dropped_and_the_connection_lives() -> None:
    quest = QuestWristInput(QuestConfig(port=0), home={"left": Pose([0.4, 0.3, 1.0], [1, 0, 0, 0]),
                                                       "right": Pose([0.4, -0.3, 1.0], [1, 0, 0, 0])})
    quest.start()
    try:
        with connect(quest.ws_url, origin=f"http://127.0.0.1:{quest.port}") as ws:
            ws.send(_frame((0.0, 1.0, 0.0), grip=1.0))  # grip engaged at a valid pose
            sent = 1
            for messages in HOSTILE.values():
                for message in messages:
                    ws.send(message)
                    sent += 1
            ws.send(_frame((0.0, 1.04, 0.0), grip=1.0))  # still the same connection, still driving
            sent += 1
            _wait(lambda: quest.counters["messages"] == sent)
            counts = quest.counters
            assert {kind: counts[kind] for kind in HOSTILE} == {kind: len(m) for kind, m in HOSTILE.items()}
            assert counts["frames"] == 2 and counts["dropped"] == sent - 2 and counts["connections"] == 1
            assert quest.status().malformed == sent - 2 - len(HOSTILE["foreign"])
            ws.ping().wait(5)  # the connection is alive
        target = quest.latest().right
        assert np.isfinite(target.pos).all() and np.isfinite(target.quat).all()
        np.testing.assert_allclose(target.pos, [0.4, -0.3, 1.04], atol=1e-9)  # moved only by the valid 4 cm
    finally:
        quest.stop()


def test_huge_numbers_never_escape_the_parser() -> None:
    from typetele.devices.quest import MessageError

    for kind, messages in HOSTILE.items():
        for message in messages:
            with pytest.raises(MessageError) as err:
                parse_message(message)
            assert err.value.kind == kind, message[:80]


def test_implausible_jumps_are_dropped_and_motion_resumes() -> None:
    now = [0.0]
    source = QuestWristInput(QuestConfig(port=0, clutch=False), clock=lambda: now[0])

    def send(pos_xr, at: float, quat=IDENTITY_XYZW) -> None:
        now[0] = at
        source.handle_text(_frame(pos_xr, quat=quat))

    send((0.0, 1.0, 0.0), 0.0)
    for i in range(1, 31):  # 1.5 m/s at 60 Hz, a brisk hand: all accepted
        send((0.0, 1.0, -0.025 * i), i / 60)
    assert source.counters["frames"] == 31
    send((0.0, 1.0, -1.75), 31 / 60)  # 1 m in one frame (60 m/s)
    half_turn = [0.0, 1.0, 0.0, 0.0]
    send((0.0, 1.0, -0.75), 32 / 60, quat=half_turn)  # a half turn in two frames (94 rad/s)
    assert source.counters["jump"] == 2 and source.counters["frames"] == 31
    np.testing.assert_allclose(source.latest().right.pos, [0.75, 0.0, 1.0])
    send((0.0, 1.0, -1.75), 1.0)  # the same place half a second later is plausible (2 m/s)
    assert source.counters["frames"] == 32
    np.testing.assert_allclose(source.latest().right.pos, [1.75, 0.0, 1.0])


def test_the_clutch_target_stays_finite_whatever_the_controller_reports() -> None:
    from typetele.devices.wrist_input import Clutch

    home = Pose([0.4, -0.3, 1.0], [1, 0, 0, 0])
    clutch = Clutch({"left": home, "right": home})
    assert np.allclose(clutch.update("right", Pose([0.0, 0.0, -1.7e308], [1, 0, 0, 0]), 1.0).pos, home.pos)
    target = clutch.update("right", Pose([0.0, 0.0, 1.7e308], [1, 0, 0, 0]), 1.0)  # the delta overflows
    assert np.isfinite(target.pos).all() and np.allclose(target.pos, home.pos)
    assert not clutch.engaged("right")  # released; it re-engages at the next valid pose
    assert np.allclose(clutch.update("right", Pose([1.0, 0.0, 0.0], [1, 0, 0, 0]), 1.0).pos, home.pos)
    np.testing.assert_allclose(clutch.update("right", Pose([1.1, 0.0, 0.0], [1, 0, 0, 0]), 1.0).pos,
                               [0.5, -0.3, 1.0])
    assert np.allclose(clutch.update("right", Pose([9.0, 0.0, 0.0], [1, 0, 0, 0]), float("nan")).pos,
                       [0.5, -0.3, 1.0])
