import json
import socket
import time

import lz4.frame
import numpy as np
import pytest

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


def _rotation(seed: int) -> np.ndarray:
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def world_hands(flexion: float = 0.4) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Studio-like world keypoints (Y-up, hands somewhere in front of the actor) and the true wrist-frame tips."""
    world, tips = {}, {}
    for i, side in enumerate(("left", "right")):
        hand = SyntheticHand(side=side)
        rot, origin = _rotation(i + 7), np.array([0.3 * (2 * i - 1), 1.1, 0.4])
        world[side] = hand.keypoints(flexion) @ rot.T + origin
        tips[side] = hand.fingertips(flexion)
    return world, tips


def test_bone_names_follow_studio():
    names = bone_names("left")
    assert names[0] == "leftHand" and names[1] == "leftThumbProximal" and names[-1] == "leftLittleTip"
    assert len(names) == 21


@pytest.mark.parametrize("compress", [False, True])
def test_packet_to_wrist_frame_fingertips_recovers_the_hand(compress):
    world, tips = world_hands()
    data = encode_packet(world, compress=compress)
    assert data[:4] == (b"\x04\x22\x4d\x18" if compress else b'{"ve')
    frame = packet_to_frame(data, timestamp=3.0)
    assert frame.valid.all() and frame.timestamp == 3.0
    for side in ("left", "right"):
        np.testing.assert_allclose(frame.hand(side), tips[side], atol=1e-9)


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


def test_decode_accepts_version_strings_and_selects_actor_by_name():
    world, _ = world_hands()
    doc = json.loads(encode_packet(world, actor="Alice"))
    doc["version"] = "3,0"
    assert "leftHand" in select_actor(doc)
    assert "leftHand" in select_actor(decode_payload(json.dumps(doc).encode()), "Alice")
    with pytest.raises(PacketError, match="Bob"):
        select_actor(doc, "Bob")


def _wait_for(predicate, timeout=2.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return False


def test_receiver_over_loopback_counts_and_skips_garbage():
    world, tips = world_hands(0.6)
    receiver = RokokoReceiver(host="127.0.0.1", port=0, stale_after_s=10.0)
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
