"""The Quest 3 WebXR wrist input end to end on loopback: a real WebSocket client, the served page."""

from __future__ import annotations

import json
import time
import urllib.request

import numpy as np
import pytest
from websockets.sync.client import connect

from typetele.control.rotations import quat_from_rotvec, quat_mul
from typetele.devices.errors import DeviceError
from typetele.devices.quest import (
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
    with connect(f"ws://127.0.0.1:{quest.port}/ws") as ws:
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


def test_oversized_message_closes_only_that_client(quest: QuestWristInput) -> None:
    from websockets.exceptions import ConnectionClosed

    with connect(f"ws://127.0.0.1:{quest.port}/ws") as ws:
        ws.send("x" * 100_000)
        with pytest.raises(ConnectionClosed):
            ws.recv(timeout=5)
    _wait(lambda: quest.status().malformed == 1)
    with connect(f"ws://127.0.0.1:{quest.port}/ws") as ws:  # the server still serves
        ws.send(json.dumps(make_message({"left": ([0, 1, 0], IDENTITY_XYZW, {})})))
        _wait(lambda: quest.status().frames == 1)


def test_stale_after_timeout_on_an_injected_clock() -> None:
    now = [0.0]
    source = QuestWristInput(QuestConfig(port=0, stale_after_s=0.2), clock=lambda: now[0])
    source.handle_text(json.dumps(make_message({"left": ([0, 1, 0], IDENTITY_XYZW, {})})))
    assert not source.latest().stale
    now[0] = 0.5
    assert source.latest().stale and source.status().stale


def test_clutch_moves_relative_to_grip_press_and_holds_on_release() -> None:
    home = {"left": Pose([0.4, 0.3, 1.0], [1, 0, 0, 0]), "right": Pose([0.4, -0.3, 1.0], [1, 0, 0, 0])}
    source = QuestWristInput(QuestConfig(port=0), home=home)

    def send(pos_xr, grip: float, quat=IDENTITY_XYZW) -> Pose:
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
