"""A raw ZeroMQ client for the station tests: it sends whatever it is given (a hostile or broken client)."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import pytest
import zmq

from typetele.station.transport import COMMAND_LIMITS, decode, encode


class RawClient:
    """A DEALER that sends whatever it is given (a hostile or broken client)."""

    def __init__(self, url: str) -> None:
        self.context = zmq.Context()
        self.sock = self.context.socket(zmq.DEALER)
        self.sock.linger = 0
        self.sock.connect(url)
        self.seq = 0

    def send(self, kind: str, fields: dict | None = None, arrays: dict | None = None, seq: int | None = None) -> None:
        self.seq = self.seq + 1 if seq is None else seq
        self.sock.send(encode(kind, self.seq, time.monotonic(), fields, arrays))

    def replies(self, timeout: float = 1.0, count: int | None = None) -> list[dict]:
        """The replies within ``timeout`` s (or the first ``count``), as dicts of kind and fields."""
        out: list[dict] = []
        deadline = time.monotonic() + timeout
        while (count is None or len(out) < count) and time.monotonic() < deadline \
                and self.sock.poll(max(1, int((deadline - time.monotonic()) * 1000))):
            message = decode(self.sock.recv(), COMMAND_LIMITS)
            out.append({"kind": message.kind, **message.fields})
        return out

    def close(self) -> None:
        if not self.sock.closed:
            self.sock.close(0)
            self.context.term()



@pytest.fixture
def raw_client() -> Iterator[Callable[[str], RawClient]]:
    """``raw_client(url)`` -> a connected :class:`RawClient` (closed after the test)."""
    made: list[RawClient] = []

    def make(url: str) -> RawClient:
        made.append(RawClient(url))
        return made[-1]

    yield make
    for client in made:
        client.close()
