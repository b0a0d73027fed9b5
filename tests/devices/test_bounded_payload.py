"""Bounded decoding of untrusted datagrams: nesting, integers, LZ4 frames."""

import json

import lz4.frame
import pytest

from typetele.devices.bounded_payload import (
    PayloadError,
    PayloadLimits,
    decode_json_datagram,
    decompress_lz4_frame,
    json_depth,
    loads_bounded,
)


@pytest.mark.parametrize(
    "text",
    [
        "{}",
        "[[1, [2]], {}]",
        '{"a": "[[[[[[", "b": [[{"c": "]]]"}]]}',
        '{"a": "quote \\" then [[[[", "b": [1]}',
        '{"a": "backslash \\\\", "b": [[["x"]]]}',
        '["\\\\\\"[[[[", [[]]]',
        '"just a string with [brackets]"',
        "17",
    ],
)
def test_json_depth_matches_the_parsed_structure(text):
    def depth(value):
        if isinstance(value, dict):
            return 1 + max(map(depth, value.values()), default=0)
        if isinstance(value, list):
            return 1 + max(map(depth, value), default=0)
        return 0

    assert json_depth(text.encode()) == depth(json.loads(text))


def test_deep_nesting_is_refused_before_parsing():
    limits = PayloadLimits(max_depth=8)
    assert loads_bounded(b"[" * 8 + b"]" * 8, limits) is not None
    for data in (b"[" * 9 + b"]" * 9, b"[" * 100_000, b'{"a":' * 50_000):
        with pytest.raises(PayloadError, match="nested") as info:
            loads_bounded(data, limits)
        assert info.value.reason == "malformed"


def test_long_integers_are_refused_and_huge_floats_become_inf():
    assert loads_bounded(b"[12345678901234567890]") == [12345678901234567890]
    for digits in (21, 400, 5000):
        with pytest.raises(PayloadError, match=f"{digits} characters"):
            loads_bounded(b"[" + b"9" * digits + b"]")
    assert loads_bounded(b"[1e400, -1e400]") == [float("inf"), -float("inf")]


def test_lz4_frames_are_capped_whatever_the_header_says():
    raw = b'{"k": "' + b"v" * 5000 + b'"}'
    assert decompress_lz4_frame(lz4.frame.compress(raw), max_bytes=len(raw)) == raw
    for store_size in (True, False):
        with pytest.raises(PayloadError) as info:
            decompress_lz4_frame(lz4.frame.compress(raw, store_size=store_size), max_bytes=len(raw) - 1)
        assert info.value.reason == "oversize"
    with pytest.raises(PayloadError) as info:
        decompress_lz4_frame(lz4.frame.compress(raw)[:-6], max_bytes=1 << 20)
    assert info.value.reason == "truncated"


def test_datagram_size_and_emptiness():
    with pytest.raises(PayloadError) as info:
        decode_json_datagram(b"")
    assert info.value.reason == "empty"
    with pytest.raises(PayloadError) as info:
        decode_json_datagram(b" " * 70_000)
    assert info.value.reason == "oversize"
    assert decode_json_datagram(lz4.frame.compress(b'{"a": [1]}')) == {"a": [1]}
