"""Fuzzing the Rokoko parser and receiver with mutations of packets as Studio streams them.

The seeds are conftest.py's Studio-format packets (one gloved actor; a suit-only actor
beside a gloved one with a face and a prop; one glove only). Mutations: byte flips,
truncations, insertions of hostile tokens, splices of two packets, JSON-level value
swaps (NaN, 400-digit integers, wrong types, deep nesting, deleted keys), LZ4 frames of
mutated JSON and mutated LZ4 frames. Every outcome must be a frame or a
:class:`PacketError`: any other exception is a receiver-killing bug.
"""

from __future__ import annotations

import json
import re
import socket
import time

import lz4.frame
import numpy as np
import pytest

from typetele.devices.rokoko import MAX_REACH_M, PacketError, RokokoReceiver, packet_to_frame

N_PARSER = 100_000
N_UDP = 3_000
UDP_PAYLOAD_MAX = 65507

TOKENS = [
    b"[", b"{", b"]", b"}", b'"', b"\\", b",", b":", b"NaN", b"Infinity", b"-Infinity", b"1e400", b"-1e400",
    b"9" * 400, b"1" * 5000, b"null", b"true", b"[]", b"{}", b"\x00", b"\xff\xfe", b"[" * 5000, b"{" * 200,
    b'"\\ud800"', b"\xc3\x28", b"-0", b"1e-400", b"0x1F", b'"version":3', b'"leftHand":',
]  # fmt: skip
VALUES = [
    b"NaN", b"Infinity", b"-Infinity", b"1e400", b"9" * 400, b"-" + b"1" * 5000, b"-10000000000000000000",
    b"1e308", b"-1e308", b"0", b"1", b"true", b"false", b"null", b'""', b'"3.0"', b'"' + b"x" * 100 + b'"',
    b"[]", b"{}", b"[1.0,2.0]", b'{"x":1}', b"1e-320", b"3", b"3.0", b'"3,0"', b"2", b"-0.0",
]  # fmt: skip
SCALAR = re.compile(rb'"(?:[^"\\]|\\.)*"|-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?|true|false|null')
MEMBER = re.compile(rb'"\w+":\{"position":\{[^{}]*\},"rotation":\{[^{}]*\}\},?|"\w+":(?:true|false),?')


class Mutator:
    """Seeded mutations of a corpus of plain-JSON documents.

    JSON-level mutations work on the text: the spans of every scalar (keys included)
    and of every bone and flag are found once, then one is replaced or removed.
    """

    def __init__(self, docs: list[dict], seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.plain = [json.dumps(d, separators=(",", ":")).encode() for d in docs]
        self.packed = [lz4.frame.compress(p) for p in self.plain]
        self.everything = self.plain + self.packed
        self.scalars = [[m.span() for m in SCALAR.finditer(p)] for p in self.plain]
        self.members = [[m.span() for m in MEMBER.finditer(p)] for p in self.plain]
        self.kinds = (
            self.flip,
            self.truncate,
            self.insert,
            self.splice,
            self.json_value,
            self.json_value,
            self.json_member,
            self.lz4_of_mutation,
            self.lz4_bytes,
            self.pristine,
        )

    def _pick(self, items):
        return items[int(self.rng.integers(len(items)))]

    def packet(self) -> bytes:
        return self._pick(self.kinds)()

    def pristine(self) -> bytes:
        return self._pick(self.everything)

    def flip(self, data: bytes | None = None) -> bytes:
        out = bytearray(self._pick(self.plain) if data is None else data)
        for _ in range(int(self.rng.integers(1, 9))):
            out[int(self.rng.integers(len(out)))] ^= int(self.rng.integers(1, 256))
        return bytes(out)

    def truncate(self, data: bytes | None = None) -> bytes:
        data = self.pristine() if data is None else data
        return data[: int(self.rng.integers(len(data)))]

    def insert(self) -> bytes:
        data = self._pick(self.plain)
        at = int(self.rng.integers(len(data)))
        token = self._pick(TOKENS) if self.rng.random() < 0.8 else self.rng.bytes(int(self.rng.integers(1, 16)))
        return data[:at] + token + data[at:]

    def splice(self) -> bytes:
        a, b = self._pick(self.plain), self._pick(self.plain)
        return a[: int(self.rng.integers(len(a)))] + b[int(self.rng.integers(len(b))) :]

    def json_value(self) -> bytes:
        """One scalar (a value, or a key) replaced by a hostile value, another key, or deep nesting."""
        i = int(self.rng.integers(len(self.plain)))
        data = self.plain[i]
        start, end = self._pick(self.scalars[i])
        roll = self.rng.random()
        if roll < 0.05:
            depth = int(self.rng.integers(30, 30000))
            value = b"[" * depth + b"]" * depth
        elif roll < 0.2:
            other_start, other_end = self._pick(self.scalars[i])
            value = data[other_start:other_end]
        else:
            value = self._pick(VALUES)
        return data[:start] + value + data[end:]

    def json_member(self) -> bytes:
        """One bone or flag removed, or its value replaced."""
        i = int(self.rng.integers(len(self.plain)))
        data = self.plain[i]
        start, end = self._pick(self.members[i])
        if self.rng.random() < 0.5:
            return data[:start] + data[end:]
        key_end = data.index(b":", start) + 1
        value_end = end - 1 if data[end - 1 : end] == b"," else end
        return data[:key_end] + self._pick(VALUES) + data[value_end:]

    def lz4_of_mutation(self) -> bytes:
        inner = self._pick((self.flip, self.insert, self.splice, self.json_value, self.json_member))()
        return lz4.frame.compress(inner, store_size=bool(self.rng.random() < 0.5))

    def lz4_bytes(self) -> bytes:
        data = self._pick(self.packed)
        roll = self.rng.random()
        if roll < 0.4:
            return self.flip(data)
        if roll < 0.7:
            return self.truncate(data)
        out = bytearray(data)  # rewrite the header's content size (bytes 6..13) and leave the checksum stale
        out[6:14] = int(self.rng.integers(0, 2**63)).to_bytes(8, "little")
        return bytes(out)


@pytest.fixture
def corpus(studio) -> list[dict]:
    pose = {side: studio.tpose_hand(side) for side in ("left", "right")}
    flexed = {side: pose[side] + np.where(np.arange(21)[:, None] % 4 == 0, [0.0, -0.03, 0.0], 0.0) for side in pose}
    return [
        studio.document([studio.actor("Operator")]),
        studio.document(
            [studio.actor("SuitOnly", gloves=()), studio.actor("Gloved", flexed, has_face=True)],
            props=[studio.prop()],
        ),
        studio.document([studio.actor("OneGlove", gloves=("right",), has_body=False)]),
    ]


def _check(frame) -> None:
    for side in ("left", "right"):
        tips = frame.hand(side)
        if tips is not None:
            assert np.all(np.isfinite(tips)) and np.linalg.norm(tips, axis=1).max() <= MAX_REACH_M


@pytest.mark.slow
def test_parser_survives_100k_mutated_packets(corpus):
    mutator = Mutator(corpus, seed=11)
    reasons: dict[str, int] = {}
    uncaught: list[str] = []
    frames = 0
    for _ in range(N_PARSER):
        data = mutator.packet()
        try:
            frame = packet_to_frame(data, 0.0)
        except PacketError as exc:
            reasons[exc.reason] = reasons.get(exc.reason, 0) + 1
            continue
        except Exception as exc:
            uncaught.append(f"{type(exc).__name__}: {exc!r:.200} for {data[:80]!r}")
            continue
        frames += 1
        _check(frame)
    assert uncaught == [], f"{len(uncaught)} uncaught of {N_PARSER}: {uncaught[:5]}"
    assert frames + sum(reasons.values()) == N_PARSER
    assert frames > N_PARSER // 20  # the mutations also produce valid frames, not only drops
    assert {"malformed", "truncated", "foreign", "no_hands", "oversize"} <= set(reasons), reasons


def test_receiver_counts_thousands_of_mutated_datagrams_over_udp_and_keeps_listening(corpus, studio):
    mutator = Mutator(corpus, seed=23)
    datagrams = [d for d in (mutator.packet() for _ in range(N_UDP + 200)) if len(d) <= UDP_PAYLOAD_MAX][:N_UDP]
    assert len(datagrams) == N_UDP
    receiver = RokokoReceiver(port=0, stale_after_s=30.0)
    with receiver, socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
        target = ("127.0.0.1", receiver.port)
        sent = pending_bytes = 0
        for data in datagrams:
            sender.sendto(data, target)
            sent, pending_bytes = sent + 1, pending_bytes + len(data) + 1024
            if pending_bytes > 96_000 or sent % 16 == 0:  # stay inside the socket's receive buffer
                _wait_until_counted(receiver, sent)
                pending_bytes = 0
        _wait_until_counted(receiver, sent)
        sender.sendto(studio.packet([studio.actor()]), target)
        _wait_until_counted(receiver, sent + 1)
        counters = receiver.counters()
        assert receiver.alive
        assert counters.packets == N_UDP + 1
        assert counters.frames + counters.dropped_total == counters.packets
        assert counters.dropped["internal"] == 0, receiver.last_error
        assert counters.frames > N_UDP // 20
        latest = receiver.latest()
        assert latest is not None and latest.valid.all() and not receiver.status().stale
    assert not receiver.alive


def _wait_until_counted(receiver: RokokoReceiver, n: int, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while receiver.counters().packets < n:
        assert receiver.alive, receiver.last_error
        assert time.monotonic() < deadline, f"{receiver.counters().packets} of {n} counted: {receiver.last_error}"
        time.sleep(0.0005)
