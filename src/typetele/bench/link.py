"""Figures of the operator-to-robot link on loopback: command latency, and link loss to arms stopped.

Everything runs as separate processes, as on two computers: a ``typetele
robot-station`` process serving the simulated robot, this process as the operator
(latency) and as an observer of the state stream, and a second operator process
(``python -m typetele.bench.link drive URL``) that drives the right arm and is killed
with SIGKILL mid-motion. Both ends read the same monotonic clock (one host), so the
one-way latency and the stop time are measured directly, not estimated.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

REST_TOLERANCE_M = 0.5e-3  # the arm is at rest once it stays this close to where it ends


@contextlib.contextmanager
def station_process(*, watchdog_s: float = 0.2, token: str | None = None, camera: bool = False,
                    start_timeout: float = 180.0, extra: tuple[str, ...] = ()
                    ) -> Iterator[tuple[subprocess.Popen[bytes], str]]:
    """A ``typetele robot-station --robot sim`` process on a free loopback port: (process, command URL)."""
    with tempfile.TemporaryDirectory(prefix="typetele-station-") as folder:
        ready = Path(folder) / "ready"
        args = [sys.executable, "-m", "typetele.cli.main", "robot-station", "--robot", "sim", "--bind",
                "tcp://127.0.0.1:0", "--watchdog", str(watchdog_s), "--ready-file", str(ready),
                "--camera" if camera else "--no-camera", *extra]
        env = dict(os.environ)
        if token is not None:
            env["TYPETELE_LINK_TOKEN"] = token
        else:
            env.pop("TYPETELE_LINK_TOKEN", None)
        process = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                   env=env)
        try:
            deadline = time.monotonic() + start_timeout
            while not ready.exists():
                if process.poll() is not None or time.monotonic() > deadline:
                    process.kill()
                    _, err = process.communicate(timeout=10)
                    raise RuntimeError(f"the robot station did not start: {err.decode(errors='replace')[-2000:]}")
                time.sleep(0.05)
            yield process, ready.read_text().strip()
        finally:
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
                try:
                    process.wait(15)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait(5)
            for stream in (process.stdout, process.stderr):
                if stream is not None:
                    stream.close()


def drive(url: str, *, speed: float = 0.1, seconds: float = 30.0, token: str | None = None) -> None:
    """The operator process: push the right arm along +x at ``speed`` m/s at 100 Hz; print DRIVING once moving."""
    from typetele.station.remote_robot import connect_robot

    robot = connect_robot(url, token=token)
    assert robot.rig is not None
    arm = robot.rig.arms["right"]
    twist = np.array([speed, 0.0, 0.0])
    end = time.monotonic() + seconds
    announced = False
    try:
        while time.monotonic() < end:
            arm.send_twist(twist, np.zeros(3))
            if not announced and np.linalg.norm(arm.applied_twist()[:3]) > 0.5 * speed:
                print("DRIVING", flush=True)
                announced = True
            time.sleep(0.01)
    finally:
        robot.close()


def measure_latency(url: str, *, commands: int = 2000, rate_hz: float = 200.0, token: str | None = None
                    ) -> dict[str, Any]:
    """Send ``commands`` zero twists and hand targets at ``rate_hz``; one-way and round-trip figures, ms."""
    from typetele.station.remote_robot import connect_robot

    robot = connect_robot(url, token=token)
    assert robot.rig is not None
    try:
        arms, hands = list(robot.rig.arms.values()), list(robot.rig.hands.values())
        targets = [hand.read_joints() for hand in hands]
        period = 1.0 / rate_hz
        deadline = time.monotonic()
        for i in range(commands):
            if i % 2 == 0:
                arms[(i // 2) % len(arms)].send_twist(np.zeros(3), np.zeros(3))
            else:
                k = (i // 2) % len(hands)
                hands[k].command(targets[k])
            deadline += period
            time.sleep(max(0.0, deadline - time.monotonic()))
        time.sleep(0.2)  # the last acknowledgements
        stats = robot.link_stats()
    finally:
        robot.close()
    return {
        "commands": commands,
        "rate_hz": rate_hz,
        "operator_to_robot_ms_p50": stats.get("link_one_way_p50_ms"),
        "operator_to_robot_ms_p99": stats.get("link_one_way_p99_ms"),
        "rtt_ms_p50": stats["link_rtt_p50_ms"],
        "rtt_ms_p99": stats["link_rtt_p99_ms"],
        "link_latency_p99_ms": stats["link_latency_p99_ms"],
        "link_drops": stats["link_drops"],
    }


def observe_kill(url: str, *, speed: float = 0.1, watch_s: float = 1.0, token: str | None = None,
                 drive_timeout: float = 60.0) -> dict[str, Any]:
    """Kill a driving operator process mid-motion; when the arm came to rest, seen on the state stream.

    Returns figures in ms (``kill_to_rest_ms``: SIGKILL to the arm at rest for good;
    ``silence_to_stop_ms``: the operator's last message to the station's stop, from the
    station's counters), the distance the palm travelled after the kill (mm), and the
    speed it was moving at (m/s).
    """
    from typetele.station.remote_robot import LinkConfig, connect_robot

    observer = connect_robot(url, token=token, config=LinkConfig(observer=True, camera=False, client="bench observer"))
    env = dict(os.environ)
    env.pop("TYPETELE_LINK_TOKEN", None)
    args = [sys.executable, "-m", "typetele.bench.link", "drive", url, "--speed", str(speed)]
    if token is not None:
        env["TYPETELE_LINK_TOKEN"] = token
    operator = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                env=env)
    samples: list[tuple[float, np.ndarray]] = []
    try:
        assert operator.stdout is not None
        deadline = time.monotonic() + drive_timeout
        line = b""
        while b"DRIVING" not in line:  # the operator prints DRIVING once the station applies its twist
            if operator.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the operator process did not drive: {operator.stderr.read().decode()[-2000:]}"
                                   if operator.stderr else "the operator process did not drive")
            line = operator.stdout.readline()
        time.sleep(0.3)  # at full speed
        side = observer.sides.index("right")
        before = _sample(observer, side)
        killed_at = time.monotonic()
        operator.send_signal(signal.SIGKILL)
        operator.wait(10)
        last_seq = -1
        end = killed_at + watch_s
        while time.monotonic() < end:
            message = observer.state()
            if message.seq != last_seq:
                last_seq = message.seq
                samples.append((message.t, np.array(message.arrays["pos"][side])))
            time.sleep(0.002)
        losses = observer.station_stats()["link_losses"]
    finally:
        if operator.poll() is None:
            operator.kill()
            operator.wait(10)
        for stream in (operator.stdout, operator.stderr):
            if stream is not None:
                stream.close()
        observer.close()
    times = np.array([t for t, _ in samples])
    positions = np.stack([p for _, p in samples])
    final = positions[-1]
    away = np.linalg.norm(positions - final, axis=1) > REST_TOLERANCE_M
    rest_index = int(np.nonzero(away)[0][-1]) + 1 if away.any() else 0
    rest_at = times[min(rest_index, len(times) - 1)]
    loss = losses[-1] if losses else None
    return {
        "speed_m_s": before[1],
        "kill_to_rest_ms": (rest_at - killed_at) * 1e3,
        "travel_after_kill_mm": float(np.linalg.norm(final - before[0]) * 1e3),
        "silence_to_stop_ms": None if loss is None else (loss["stopped_at"] - loss["heard_last"]) * 1e3,
        "kill_to_stop_command_ms": None if loss is None else (loss["stopped_at"] - killed_at) * 1e3,
    }


def _sample(robot: Any, side: int, span: float = 0.1) -> tuple[np.ndarray, float]:
    """The palm position now and its speed over the last ``span`` s, m/s."""
    first = robot.state()
    time.sleep(span)
    last = robot.state()
    p0, p1 = first.arrays["pos"][side], last.arrays["pos"][side]
    return np.array(p1), float(np.linalg.norm(p1 - p0) / max(last.t - first.t, 1e-6))


def run_link_bench(*, commands: int = 2000, rate_hz: float = 200.0, kills: int = 3, watchdog_s: float = 0.2,
                   speed: float = 0.1, encrypted: bool = False) -> dict[str, Any]:
    """Latency on loopback, then ``kills`` operator processes killed mid-motion; the figures.

    ``encrypted``: the station and every operator take a (fresh) token, so the link runs CURVE as it does
    off loopback.
    """
    import secrets

    token = secrets.token_urlsafe(24) if encrypted else None
    result: dict[str, Any] = {"watchdog_ms": watchdog_s * 1e3, "encrypted": encrypted}
    with station_process(watchdog_s=watchdog_s, token=token) as (_, url):
        result.update(measure_latency(url, commands=commands, rate_hz=rate_hz, token=token))
        runs = [observe_kill(url, speed=speed, token=token) for _ in range(kills)]
    rest = [r["kill_to_rest_ms"] for r in runs]
    result.update({
        "kills": kills,
        "speed_m_s": float(np.mean([r["speed_m_s"] for r in runs])),
        "link_loss_to_stop_ms": float(np.max(rest)),
        "link_loss_to_stop_ms_mean": float(np.mean(rest)),
        "silence_to_stop_ms_max": float(np.max([r["silence_to_stop_ms"] for r in runs
                                                 if r["silence_to_stop_ms"] is not None] or [np.nan])),
        "travel_after_kill_mm_max": float(np.max([r["travel_after_kill_mm"] for r in runs])),
    })
    return result


def _main(argv: list[str]) -> int:
    """``python -m typetele.bench.link drive URL [--speed V] [--seconds S]`` (token from TYPETELE_LINK_TOKEN)."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m typetele.bench.link")
    sub = parser.add_subparsers(dest="command", required=True)
    d = sub.add_parser("drive", help="drive the right arm of the robot station at URL until killed")
    d.add_argument("url")
    d.add_argument("--speed", type=float, default=0.1)
    d.add_argument("--seconds", type=float, default=30.0)
    args = parser.parse_args(argv)
    drive(args.url, speed=args.speed, seconds=args.seconds, token=os.environ.get("TYPETELE_LINK_TOKEN") or None)
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
