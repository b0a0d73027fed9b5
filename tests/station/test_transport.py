"""The wire protocol: frames built by hand from its documented layout, round trips, and hostile frames.

The hand-built frames follow the module's description (``b"TT"``, version byte,
topic byte, big-endian u32 header length, a msgpack map, the arrays' raw bytes back
to back) with ``struct`` and ``msgpack`` directly, not with :func:`encode`.
"""

from __future__ import annotations

import pickle
import struct

import msgpack
import numpy as np
import pytest

from typetele.station.errors import FRAME_REASONS, EndpointError, MalformedFrame
from typetele.station.transport import (
    COMMAND,
    COMMAND_LIMITS,
    STATE,
    STREAM_LIMITS,
    decode,
    encode,
    parse_endpoint,
    topic_prefix,
)


def raw_frame(header: dict, payload: bytes = b"", *, topic: bytes = b"Q", magic: bytes = b"TT", version: int = 1,
              header_len: int | None = None) -> bytes:
    packed = msgpack.packb(header, use_bin_type=True)
    length = len(packed) if header_len is None else header_len
    return magic + bytes([version]) + topic + struct.pack(">I", length) + packed + payload


def twist_header(**overrides: object) -> dict:
    header = {"kind": "twist", "seq": 7, "t": 12.5, "fields": {"side": "right"},
              "arrays": [["linear", "<f8", [3]], ["angular", "<f8", [3]]]}
    header.update(overrides)
    return header


TWIST_PAYLOAD = np.array([0.1, 0.0, -0.05], "<f8").tobytes() + np.array([0.0, 0.2, 0.0], "<f8").tobytes()


def test_a_hand_built_twist_decodes_as_documented() -> None:
    message = decode(raw_frame(twist_header(), TWIST_PAYLOAD), COMMAND_LIMITS)
    assert (message.kind, message.seq, message.t, message.fields) == ("twist", 7, 12.5, {"side": "right"})
    np.testing.assert_array_equal(message.arrays["linear"], [0.1, 0.0, -0.05])
    np.testing.assert_array_equal(message.arrays["angular"], [0.0, 0.2, 0.0])


def test_encode_writes_the_documented_layout() -> None:
    frame = encode("twist", 7, 12.5, {"side": "right"}, {"linear": [0.1, 0.0, -0.05], "angular": [0.0, 0.2, 0.0]})
    assert frame[:4] == b"TT\x01Q" == topic_prefix(COMMAND)
    (length,) = struct.unpack(">I", frame[4:8])
    header = msgpack.unpackb(frame[8:8 + length])
    assert header == twist_header()
    assert frame[8 + length:] == TWIST_PAYLOAD


def test_state_round_trip_keeps_shapes_and_dtypes() -> None:
    q = np.random.default_rng(0).normal(size=(2, 16))
    frame = encode("state", 3, 1.0, {"sides": ["left", "right"], "stopped": False, "stop_reason": "", "driven": True},
                   {"pos": np.ones((2, 3)), "quat": np.tile([1.0, 0, 0, 0], (2, 1)), "twist": np.zeros((2, 6)),
                    "q": q, "effort": -q})
    message = decode(frame, STREAM_LIMITS, topics=(STATE,))
    np.testing.assert_array_equal(message.arrays["q"], q)
    assert message.arrays["q"].dtype == np.float64 and not message.arrays["q"].flags.writeable
    assert message.topic == STATE


@pytest.mark.parametrize(("frame", "reason"), [
    (b"", "short"),
    (b"TT\x01Q\x00", "short"),
    (b"ZMTP" + bytes(40), "magic"),
    (raw_frame(twist_header(), TWIST_PAYLOAD, version=2), "magic"),
    (raw_frame(twist_header(), TWIST_PAYLOAD, header_len=1 << 30), "oversize"),
    (b"TT\x01Q" + struct.pack(">I", 3) + b"\xc1\xc1\xc1", "header"),  # 0xc1 is never valid msgpack
    (raw_frame([1, 2, 3]), "header"),  # type: ignore[arg-type]
    (b"TT\x01Q" + struct.pack(">I", 6) + b"\x91" * 5 + b"\xc0", "header"),  # not a map
    (raw_frame(twist_header(kind="launch")), "schema"),
    (raw_frame(twist_header(kind=7)), "schema"),
    (raw_frame(twist_header(seq=-1), TWIST_PAYLOAD), "schema"),
    (raw_frame(twist_header(seq=True), TWIST_PAYLOAD), "schema"),
    (raw_frame(twist_header(t="now"), TWIST_PAYLOAD), "schema"),
    (raw_frame(twist_header(t=float("nan")), TWIST_PAYLOAD), "non_finite"),
    (raw_frame(twist_header(fields={}), TWIST_PAYLOAD), "schema"),
    (raw_frame(twist_header(fields={"side": 3}), TWIST_PAYLOAD), "schema"),
    (raw_frame(twist_header(), TWIST_PAYLOAD, topic=b"S"), "topic"),
    (raw_frame(twist_header(), TWIST_PAYLOAD[:-8]), "array"),
    (raw_frame(twist_header(), TWIST_PAYLOAD + b"\x00"), "array"),
    (raw_frame(twist_header(arrays=[["linear", "<f8", [4]], ["angular", "<f8", [3]]]), TWIST_PAYLOAD + bytes(8)),
     "array"),
    (raw_frame(twist_header(arrays=[["linear", "<f4", [3]], ["angular", "<f8", [3]]]), TWIST_PAYLOAD), "array"),
    (raw_frame(twist_header(arrays=[["linear", "<f8", [3]]]), TWIST_PAYLOAD[:24]), "array"),
    (raw_frame(twist_header(arrays=[["linear", "|O", [3]], ["angular", "<f8", [3]]]), TWIST_PAYLOAD), "array"),
    (raw_frame(twist_header(arrays=[["linear", "<f8", [3]], ["linear", "<f8", [3]]]), TWIST_PAYLOAD), "array"),
    (raw_frame(twist_header(arrays="all"), TWIST_PAYLOAD), "array"),
    (raw_frame(twist_header(), np.array([np.nan, 0, 0, 0, 0, 0], "<f8").tobytes()), "non_finite"),
    (raw_frame(twist_header(), np.array([0, 0, 0, 0, np.inf, 0], "<f8").tobytes()), "non_finite"),
    (b"TT\x01Q" + struct.pack(">I", 4) + b"\xc7\x01\x05a", "header"),  # an ext type
])
def test_malformed_frames_are_refused_with_their_reason(frame: bytes, reason: str) -> None:
    assert reason in FRAME_REASONS
    with pytest.raises(MalformedFrame) as caught:
        decode(frame, COMMAND_LIMITS)
    assert caught.value.reason == reason


def test_a_pickle_is_not_a_message() -> None:
    with pytest.raises(MalformedFrame) as caught:
        decode(pickle.dumps({"kind": "twist"}), COMMAND_LIMITS)
    assert caught.value.reason == "magic"


def test_a_frame_over_the_bound_is_refused_before_it_is_read() -> None:
    big = raw_frame(twist_header(), TWIST_PAYLOAD + bytes(COMMAND_LIMITS.max_frame_bytes))
    with pytest.raises(MalformedFrame, match="oversize"):
        decode(big, COMMAND_LIMITS)


def test_a_huge_declared_array_is_refused_without_allocating() -> None:
    header = {"kind": "hand", "seq": 1, "t": 0.0, "fields": {"side": "left"}, "arrays": [["q", "<f8", [1 << 40]]]}
    with pytest.raises(MalformedFrame) as caught:
        decode(raw_frame(header), COMMAND_LIMITS)
    assert caught.value.reason == "array"


def test_random_bytes_only_ever_raise_malformed_frame() -> None:
    rng = np.random.default_rng(1)
    good = raw_frame(twist_header(), TWIST_PAYLOAD)
    for _ in range(3000):
        if rng.random() < 0.5:
            frame = rng.integers(0, 256, rng.integers(0, 200), dtype=np.uint8).tobytes()
            if rng.random() < 0.5:
                frame = b"TT\x01Q" + frame
        else:  # flip bytes of a good frame
            data = bytearray(good)
            for i in rng.integers(0, len(data), rng.integers(1, 6)):
                data[i] = int(rng.integers(0, 256))
            frame = bytes(data)
        try:
            decode(frame, COMMAND_LIMITS)
        except MalformedFrame as exc:
            assert exc.reason in FRAME_REASONS


@pytest.mark.parametrize(("text", "host", "port", "loopback"), [
    ("tcp://127.0.0.1:5555", "127.0.0.1", 5555, True),
    ("tcp://localhost:0", "localhost", 0, True),
    ("tcp://[::1]:6000", "::1", 6000, True),
    ("tcp://0.0.0.0:5555", "0.0.0.0", 5555, False),
    ("tcp://*:5555", "*", 5555, False),
    ("tcp://192.168.1.20:5555", "192.168.1.20", 5555, False),
])
def test_endpoints(text: str, host: str, port: int, loopback: bool) -> None:
    endpoint = parse_endpoint(text)
    assert (endpoint.host, endpoint.port, endpoint.loopback) == (host, port, loopback)
    assert parse_endpoint(endpoint.url()) == endpoint


@pytest.mark.parametrize("text", ["127.0.0.1:5555", "tcp://127.0.0.1", "tcp://127.0.0.1:70000", "udp://h:1",
                                  "tcp://:5555", "tcp://h:5x"])
def test_bad_endpoints_are_refused_with_the_form(text: str) -> None:
    with pytest.raises(EndpointError, match="tcp://HOST:PORT"):
        parse_endpoint(text)
