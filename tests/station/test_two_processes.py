"""Two computers on one host: a ``typetele robot-station`` process serving the simulated robot, operator
processes that drive it, and this process watching the state stream as an observer.

The operator is killed with SIGKILL mid-motion; the station must stop the arm within
its watchdog time, measured on the arm's own motion as the station streams it.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from typetele.bench.link import observe_kill, station_process
from typetele.station.errors import LinkAuthError
from typetele.station.remote_robot import connect_robot

WATCHDOG_S = 0.2
pytestmark = pytest.mark.slow


def test_killing_the_operator_mid_motion_stops_the_arm_within_the_watchdog_time() -> None:
    speed = 0.1
    with station_process(watchdog_s=WATCHDOG_S) as (process, url):
        result = observe_kill(url, speed=speed)
        with connect_robot(url) as robot:  # the dead operator's link has lapsed: a new one takes over
            assert robot.status()["driven"]
            assert robot.status()["stopped"] is False
            np.testing.assert_array_equal(robot.rig.arms["right"].applied_twist(), np.zeros(6))  # type: ignore
    assert process.returncode == 0  # SIGTERM ends the station cleanly
    assert result["speed_m_s"] > 0.5 * speed  # it was moving when the operator died
    # the station stopped the arm one watchdog period after the operator's last message
    assert WATCHDOG_S * 1e3 <= result["silence_to_stop_ms"] <= WATCHDOG_S * 1e3 + 100
    assert result["kill_to_stop_command_ms"] <= WATCHDOG_S * 1e3 + 100
    # and the arm came to rest: the watchdog time, then the simulated arm's own settling
    assert result["kill_to_rest_ms"] < WATCHDOG_S * 1e3 + 500, result
    assert result["travel_after_kill_mm"] < speed * (WATCHDOG_S + 0.1) * 1e3 + 30, result


def test_a_wrong_token_is_refused_by_another_process() -> None:
    token = "station-token-for-the-test"
    with station_process(token=token) as (_, url):
        with pytest.raises(LinkAuthError, match="refused the token"):
            connect_robot(url, token="not-the-station-token")
        with pytest.raises(LinkAuthError, match="needs a token"):
            connect_robot(url, token=None)
        with connect_robot(url, token=token) as robot:
            assert set(robot.rig.arms) == {"left", "right"}  # type: ignore[union-attr]
            stats = robot.station_stats()
    # neither stranger got as far as a command (a wrong token's CURVE keys fail the handshake before ZAP)
    assert stats["commands"].get("hello") == 1, stats


@pytest.mark.parametrize(("args", "message"), [
    (["--bind", "tcp://0.0.0.0:5555"], "error: refusing to bind tcp://0.0.0.0:5555 without authentication"),
    (["--bind", "tcp://*:5555"], "error: refusing to bind tcp://*:5555 without authentication"),
    (["--bind", "tcp://10.0.0.5:5555", "--token", "short"], "error: a link token must be at least 8"),
    (["--bind", "127.0.0.1:5555"], "error: --bind '127.0.0.1:5555' must look like tcp://HOST:PORT"),
    (["--record", "out", "--no-camera"], "error: --record needs the camera"),
    (["--robot", "no-such-rig.toml"], "is neither 'sim' nor a rig file"),
])
def test_the_command_line_refuses_bad_arguments_in_one_line(args: list[str], message: str) -> None:
    env = {k: v for k, v in os.environ.items() if k != "TYPETELE_LINK_TOKEN"}
    done = subprocess.run([sys.executable, "-m", "typetele.cli.main", "robot-station", *args],
                          capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 2
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
