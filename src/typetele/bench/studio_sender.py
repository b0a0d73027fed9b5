"""A stand-in for Rokoko Studio on another machine: two gloved hands streamed as Studio's JSON v3 datagrams.

Run in a process of its own (``python -m typetele.bench.studio_sender --port P``), so
the sender shares no interpreter with the session it feeds, as Studio does not. Both
hands open and close together every ``period_s`` (the synthetic glove's sweep); the
datagrams carry all 63 bones, as Studio's do (:func:`~typetele.devices.rokoko.encode_packet`).
"""

from __future__ import annotations

import argparse
import socket
import time

import numpy as np

from typetele.devices.rokoko import encode_packet
from typetele.devices.synthetic_hand import SyntheticHand

SIDES = ("left", "right")
WORLD_OFFSET = {"left": np.array([-0.3, 0.4, 1.1]), "right": np.array([0.3, 0.4, 1.1])}  # m, in front of the actor


def flexion_at(t: float, period_s: float) -> float:
    """The sweep: 0 (open) at t = 0, 1 (closed) at half a period, s."""
    return float(0.5 - 0.5 * np.cos(2.0 * np.pi * t / period_s))


def packet_at(hands: dict[str, SyntheticHand], t: float, period_s: float) -> bytes:
    """The datagram of both hands at ``t`` s of the sweep."""
    flexion = flexion_at(t, period_s)
    return encode_packet({s: hands[s].keypoints(flexion) + WORLD_OFFSET[s] for s in SIDES}, timestamp=t)


def stream(port: int, *, host: str = "127.0.0.1", rate_hz: float = 100.0, seconds: float = 60.0,
           period_s: float = 3.0) -> int:
    """Send ``rate_hz`` datagrams a second to ``host:port`` for ``seconds``; returns how many were sent."""
    hands = {s: SyntheticHand(side=s) for s in SIDES}  # type: ignore[arg-type]
    period = 1.0 / rate_hz
    sent = 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        start = time.perf_counter()
        while (t := time.perf_counter() - start) < seconds:
            sock.sendto(packet_at(hands, t, period_s), (host, port))
            sent += 1
            delay = start + sent * period - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
    return sent


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, required=True, help="UDP port of the receiver")
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--rate", type=float, default=100.0, help="datagrams per second")
    parser.add_argument("--seconds", type=float, default=60.0)
    args = parser.parse_args(argv)
    stream(args.port, host=args.host, rate_hz=args.rate, seconds=args.seconds)


if __name__ == "__main__":
    main()
