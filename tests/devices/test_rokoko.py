"""Rokoko Studio custom streaming: packets as Studio sends them (see conftest.py), over real UDP."""

import json
import socket
import time

import lz4.frame
import numpy as np
import pytest
from typer.main import get_command

from typetele.cli.main import app
from typetele.devices import HandInput
from typetele.devices.rokoko import (
    PacketError,
    RokokoReceiver,
    bone_names,
    decode_payload,
    encode_packet,
    packet_to_frame,
    select_actor,
    to_wrist_frame,
)
from typetele.devices.synthetic_hand import SyntheticHand

TIPS = [4, 8, 12, 16, 20]


def _rotation(seed: int) -> np.ndarray:
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def world_hands(flexion: float = 0.4) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Right-handed world keypoints (hands somewhere in front of the actor) and the true wrist-frame tips."""
    world, tips = {}, {}
    for i, side in enumerate(("left", "right")):
        hand = SyntheticHand(side=side)
        rot, origin = _rotation(i + 7), np.array([0.3 * (2 * i - 1), 0.4, 1.1])
        world[side] = hand.keypoints(flexion) @ rot.T + origin
        tips[side] = hand.fingertips(flexion)
    return world, tips


def flexed_right_hand() -> np.ndarray:
    """(21, 3) m a right hand in its own wrist frame, written out point by point.

    Frame: +x wrist to middle knuckle, +y towards the thumb, +z out of the back of the
    hand. The index is bent 90 degrees at its middle joint and the little finger is
    curled, so both tips are on the palm side (z < 0); the others are straight.
    """
    return np.array(
        [
            [0.0, 0.0, 0.0],  # wrist
            [0.025, 0.022, -0.012], [0.050, 0.045, -0.020], [0.070, 0.060, -0.025], [0.090, 0.070, -0.030],
            [0.090, 0.024, 0.0], [0.131, 0.024, 0.0], [0.131, 0.024, -0.024], [0.131, 0.024, -0.044],
            [0.094, 0.0, 0.0], [0.139, 0.0, 0.0], [0.167, 0.0, 0.0], [0.188, 0.0, 0.0],
            [0.088, -0.019, 0.0], [0.130, -0.019, 0.0], [0.157, -0.019, 0.0], [0.178, -0.019, 0.0],
            [0.079, -0.036, 0.0], [0.105, -0.036, -0.020], [0.100, -0.036, -0.040], [0.085, -0.036, -0.045],
        ]
    )  # fmt: skip


def own_frame_pose(side: str) -> np.ndarray:
    """The pose in the wrist frame of ``side``: a left hand's +y points to its little finger (a mirror)."""
    return flexed_right_hand() * ([1.0, -1.0, 1.0] if side == "left" else 1.0)


def test_bone_names_follow_studio():
    names = bone_names("left")
    assert names[0] == "leftHand" and names[1] == "leftThumbProximal" and names[-1] == "leftLittleTip"
    assert len(names) == 21


def test_tpose_hands_in_unity_axes_keep_flexed_tips_on_the_palm_side(studio):
    """An independent known pose written straight in Unity's axes (Y up, Z forward, X to the actor's right).

    The actor faces +Z in a T-pose, palms down: each hand's +x runs out along the arm
    (-X for the left, +X for the right), its back faces +Y and both thumbs point
    forward (+Z). The flexed index and little tips must come back below the palm (z < 0).
    """
    pose = flexed_right_hand()
    a, y_thumb, c = pose[:, 0], pose[:, 1], pose[:, 2]
    left_wrist, right_wrist = np.array([-0.7, 1.45, 0.1]), np.array([0.7, 1.45, 0.1])
    unity = {
        "left": left_wrist + np.stack([-a, c, y_thumb], axis=1),
        "right": right_wrist + np.stack([a, c, y_thumb], axis=1),
    }
    frame = packet_to_frame(studio.packet([studio.actor(hands=unity)]), timestamp=1.0)
    for side in ("left", "right"):
        tips = frame.hand(side)
        assert tips is not None
        np.testing.assert_allclose(tips, own_frame_pose(side)[TIPS], atol=1e-3)
        assert tips[1, 2] < -0.04 and tips[4, 2] < -0.04  # index and little below the palm
    assert frame.hand("right")[0, 1] > 0.05 and frame.hand("left")[0, 1] < -0.05  # thumbs: +y right, -y left


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_known_pose_through_the_blender_mirror_comes_back_within_a_millimetre(studio, seed):
    """The pose placed anywhere in a right-handed Z-up world, taken to Studio's axes by the inverse of the
    Blender plugin's (-x, -z, y): (x, y, z) -> (-x, z, -y)."""
    hands = {}
    for i, side in enumerate(("left", "right")):
        world = own_frame_pose(side) @ _rotation(10 * seed + i).T + np.array([0.3 * (2 * i - 1), 0.5, 1.2])
        hands[side] = np.stack([-world[:, 0], world[:, 2], -world[:, 1]], axis=1)
    frame = packet_to_frame(studio.packet([studio.actor(hands=hands)]), timestamp=0.0)
    for side in ("left", "right"):
        err = np.linalg.norm(frame.hand(side) - own_frame_pose(side)[TIPS], axis=1)
        assert err.max() < 1e-3, (side, err)


@pytest.mark.parametrize("compress", [False, True])
def test_encode_packet_round_trips_through_the_parser(compress):
    """Self-consistency of the simulated sender (the format itself is tested against conftest's packets)."""
    world, tips = world_hands()
    data = encode_packet(world, compress=compress)
    assert data[:4] == (b"\x04\x22\x4d\x18" if compress else b'{"ve')
    frame = packet_to_frame(data, timestamp=3.0)
    assert frame.valid.all() and frame.timestamp == 3.0
    for side in ("left", "right"):
        np.testing.assert_allclose(frame.hand(side), tips[side], atol=1e-9)
    doc = decode_payload(data)
    assert len(doc["scene"]["actors"][0]["body"]) == 63 and doc["version"] == 3.0


def test_wrist_frame_is_independent_of_the_world_pose():
    hand = SyntheticHand(side="right")
    points = hand.keypoints(0.7)
    a = to_wrist_frame(points @ _rotation(1).T + 1.0, "right")
    b = to_wrist_frame(points @ _rotation(2).T - 2.0, "right")
    np.testing.assert_allclose(a, b, atol=1e-12)


def test_one_missing_hand_is_marked_invalid():
    world, _ = world_hands()
    frame = packet_to_frame(encode_packet({"right": world["right"]}), 0.0)
    assert frame.valid.tolist() == [False, True]
    assert frame.hand("left") is None


def test_the_gloved_actor_is_taken_not_the_first_with_hand_bones(studio):
    """Studio streams every hand bone of a glove-less actor too; only ``meta`` tells them apart."""
    pose = {side: np.asarray(studio.tpose_hand(side)) for side in ("left", "right")}
    flexed = {side: pose[side].copy() for side in pose}
    for side in flexed:
        flexed[side][8, 1] -= 0.04  # index tip pressed 4 cm below the palm
    suit_only = studio.actor("SuitOnly", hands=pose, gloves=())
    gloved = studio.actor("Gloved", hands=flexed)
    frame = packet_to_frame(studio.packet([suit_only, gloved]), 0.0)
    assert frame.valid.all()
    assert frame.hand("right")[1, 2] == pytest.approx(-0.04, abs=1e-3)
    named = packet_to_frame(studio.packet([suit_only, gloved]), 0.0, actor="Gloved")
    np.testing.assert_allclose(named.tips, frame.tips)
    with pytest.raises(PacketError, match="has no gloves") as info:
        packet_to_frame(studio.packet([suit_only, gloved]), 0.0, actor="SuitOnly")
    assert info.value.reason == "no_hands"
    with pytest.raises(PacketError) as info:
        packet_to_frame(studio.packet([suit_only]), 0.0)
    assert info.value.reason == "no_hands"


def test_a_hand_whose_glove_is_absent_is_invalid(studio):
    right_only = studio.actor("Ana", gloves=("right",))
    frame = packet_to_frame(studio.packet([right_only]), 0.0)
    assert frame.valid.tolist() == [False, True]
    assert frame.hand("left") is None


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        (b"", "empty"),
        (b"\xff\xfe\x00garbage\x81", "malformed"),
        (b'{"version": 3, "scene": {"actors": [', "truncated"),
        (lz4.frame.compress(b'{"version": 3}' * 50)[:30], "truncated"),
        (b"\x04\x22\x4d\x18 not really lz4", "malformed"),
        (b"[1, 2, 3]", "foreign"),
        (json.dumps({"hello": "world"}).encode(), "foreign"),
        (json.dumps({"version": 2, "scene": {"actors": []}}).encode(), "foreign"),
        (json.dumps({"version": 3, "scene": {"actors": [{"name": "a", "body": {"hip": {}}}]}}).encode(), "no_hands"),
    ],
)
def test_bad_packets_raise_with_a_reason(data, reason):
    with pytest.raises(PacketError) as info:
        packet_to_frame(data, 0.0)
    assert info.value.reason == reason


def _lz4_frame_claiming(size: int) -> bytes:
    """20 bytes: an LZ4 frame header whose content size says ``size``, then one stored 1-byte block."""
    context = lz4.frame.create_compression_context()
    header = lz4.frame.compress_begin(context, source_size=size, block_size=lz4.frame.BLOCKSIZE_MAX64KB)
    return header + (1 | 1 << 31).to_bytes(4, "little") + b"{"


def _hostile_datagrams(studio) -> dict[str, bytes]:
    base = studio.document([studio.actor()])
    text = json.dumps(base, separators=(",", ":"))
    x = f"{base['scene']['actors'][0]['body']['leftIndexTip']['position']['x']}"
    at = text.index('"leftIndexTip":{"position":{"x":') + len('"leftIndexTip":{"position":{"x":')
    assert text[at : at + len(x)] == x
    return {
        "version NaN": text.replace('"version":3.0', '"version":NaN').encode(),
        "version Infinity": text.replace('"version":3.0', '"version":Infinity').encode(),
        "version -Infinity": text.replace('"version":3.0', '"version":-Infinity').encode(),
        "version 1e400": text.replace('"version":3.0', '"version":1e400').encode(),
        "deeply nested": b'{"version":3,"scene":' + b"[" * 30000 + b"]" * 30000 + b"}",
        "deeply nested, open": b"[" * 60000,
        "deeply nested LZ4": lz4.frame.compress(b"[" * 400000 + b"]" * 400000),
        "5000-digit number": ('{"version":3,"fps":' + "7" * 5000 + "}").encode(),
        "400-digit bone value": (text[:at] + "9" * 400 + text[at + len(x) :]).encode(),
        "1e400 bone value": (text[:at] + "1e400" + text[at + len(x) :]).encode(),
        "LZ4 header claiming 2^62 bytes": _lz4_frame_claiming(2**62),
        "LZ4 bomb without content size": lz4.frame.compress(b" " * (3 << 20), store_size=False),
    }


def test_hostile_datagrams_are_counted_not_raised(studio):
    receiver = RokokoReceiver(port=0)
    hostile = _hostile_datagrams(studio)
    assert len(hostile["LZ4 header claiming 2^62 bytes"]) == 20
    for name, data in hostile.items():
        assert receiver.handle(data) is None or name == "1e400 bone value", name
    counters = receiver.counters()
    assert counters.packets == len(hostile)
    assert counters.dropped["internal"] == 0, receiver.last_error
    assert counters.dropped["oversize"] == 2  # the two LZ4 bombs
    frame = receiver.handle(studio.packet([studio.actor()]))
    assert frame is not None and frame.valid.all()


def test_a_non_finite_bone_invalidates_only_its_hand(studio):
    data = _hostile_datagrams(studio)["1e400 bone value"]
    frame = packet_to_frame(data, 0.0)
    assert frame.valid.tolist() == [False, True]


def test_lz4_frames_are_bounded_before_allocation():
    for data in (_lz4_frame_claiming(2**62), _lz4_frame_claiming(2 << 20), lz4.frame.compress(b"[]" * (1 << 20))):
        with pytest.raises(PacketError) as info:
            decode_payload(data)
        assert info.value.reason == "oversize"


def test_decode_accepts_version_strings_and_selects_actor_by_name():
    world, _ = world_hands()
    doc = json.loads(encode_packet(world, actor="Alice"))
    doc["version"] = "3,0"
    assert "leftHand" in select_actor(doc)
    assert "leftHand" in select_actor(decode_payload(json.dumps(doc).encode()), "Alice")
    with pytest.raises(PacketError, match="Bob"):
        select_actor(doc, "Bob")


def _wait_for(predicate, timeout=5.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return False


def test_receiver_over_loopback_counts_and_skips_garbage():
    world, tips = world_hands(0.6)
    receiver = RokokoReceiver(port=0, stale_after_s=10.0)
    assert isinstance(receiver, HandInput)
    receiver.start()
    try:
        sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        target = ("127.0.0.1", receiver.port)
        for packet in (
            b"\x00\x01garbage",
            b'{"version": 3, "sce',
            b'{"foreign": true}',
            encode_packet(world, compress=True),
        ):
            sender.sendto(packet, target)
        sender.close()
        assert _wait_for(lambda: receiver.counters().packets == 4)
        counters = receiver.counters()
        assert counters.frames == 1
        assert counters.dropped["malformed"] == 1
        assert counters.dropped["truncated"] == 1
        assert counters.dropped["foreign"] == 1
        frame = receiver.latest()
        assert frame is not None
        np.testing.assert_allclose(frame.hand("right"), tips["right"], atol=1e-6)
        assert not receiver.status().stale
        assert receiver.status().dropped == 3
    finally:
        receiver.stop()
    assert receiver._thread is None


def test_hostile_datagrams_over_udp_leave_the_thread_listening(studio):
    """Each datagram that killed the thread before, then a real frame: all counted, the frame delivered."""
    hostile = [d for d in _hostile_datagrams(studio).values() if len(d) <= 65507]
    assert len(hostile) >= 10
    receiver = RokokoReceiver(port=0, stale_after_s=10.0)
    with receiver, socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
        target = ("127.0.0.1", receiver.port)
        for i, data in enumerate(hostile, start=1):
            sender.sendto(data, target)
            assert _wait_for(lambda i=i: receiver.counters().packets == i), (i, receiver.last_error)
        sender.sendto(studio.packet([studio.actor()]), target)
        assert _wait_for(lambda: receiver.counters().frames >= 2)
        counters = receiver.counters()
        assert counters.packets == len(hostile) + 1
        assert counters.dropped["internal"] == 0, receiver.last_error
        assert receiver.alive and not receiver.status().stale
    assert not receiver.alive


def test_receiver_binds_loopback_unless_told_otherwise():
    receiver = RokokoReceiver(port=0)
    assert receiver.host == "127.0.0.1"
    with receiver:
        assert receiver._sock.getsockname()[0] == "127.0.0.1"
    with RokokoReceiver(host="0.0.0.0", port=0) as everywhere:
        assert everywhere._sock.getsockname()[0] == "0.0.0.0"


@pytest.mark.parametrize("command", ["calibrate", "map"])
def test_cli_listens_on_loopback_by_default_and_takes_an_actor_name(command):
    options = {p.name: p for p in get_command(app).commands[command].params}
    assert "--host" in options["host"].opts and options["host"].default == "127.0.0.1"
    assert "--actor" in options["actor"].opts and options["actor"].default is None


def test_receiver_reports_stale_data_after_its_timeout():
    now = [10.0]
    receiver = RokokoReceiver(port=0, stale_after_s=0.25, clock=lambda: now[0])
    assert receiver.status().stale and receiver.status().age_s is None
    world, _ = world_hands()
    assert receiver.handle(encode_packet(world)) is not None
    now[0] += 0.1
    assert not receiver.status().stale
    now[0] += 0.3
    status = receiver.status()
    assert status.stale and status.age_s == pytest.approx(0.4)


def test_port_in_use_is_a_clear_error():
    blocker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    blocker.bind(("127.0.0.1", 0))
    try:
        receiver = RokokoReceiver(host="127.0.0.1", port=blocker.getsockname()[1])
        with pytest.raises(Exception, match="cannot listen"):
            receiver.start()
    finally:
        blocker.close()
