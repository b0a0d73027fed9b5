"""Scripted and replayed wrist input: waypoints, seeded noise, JSON Lines round trip, staleness."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from typetele.devices.errors import DeviceError, StreamFileError
from typetele.devices.quest import QuestWristInput
from typetele.devices.robot import Pose
from typetele.devices.wrist_input import (
    Buttons,
    ReplayWristInput,
    ScriptedWristInput,
    Waypoint,
    WristFrame,
    WristInput,
    read_wrist_stream,
    write_wrist_stream,
)

YAW90 = [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]


def _script(**kwargs) -> ScriptedWristInput:
    now = kwargs.pop("now", [0.0])
    return ScriptedWristInput([
        Waypoint(0.0, Pose([0, 0, 1], [1, 0, 0, 0]), None, {"left": Buttons(grip=1.0)}),
        Waypoint(2.0, Pose([1, 0, 1], YAW90), Pose([0, -1, 1], [1, 0, 0, 0])),
    ], clock=lambda: now[0], **kwargs)


def test_every_source_satisfies_the_protocol() -> None:
    for source in (_script(), ReplayWristInput([WristFrame(None, None)]), QuestWristInput()):
        assert isinstance(source, WristInput)


def test_scripted_interpolates_and_holds() -> None:
    now = [10.0]
    source = _script(now=now)
    assert source.latest() is None
    source.start()
    now[0] = 11.0
    frame = source.latest()
    np.testing.assert_allclose(frame.left.pos, [0.5, 0, 1])
    np.testing.assert_allclose(frame.left.quat, [np.cos(np.pi / 8), 0, 0, np.sin(np.pi / 8)], atol=1e-9)
    assert frame.right is None and frame.buttons["left"].grip == 1.0  # untracked until its first waypoint
    now[0] = 15.0
    np.testing.assert_allclose(source.latest().right.pos, [0, -1, 1])


def test_scripted_noise_is_seeded() -> None:
    a, b, c = _script(noise_pos_m=0.01, seed=4), _script(noise_pos_m=0.01, seed=4), _script(noise_pos_m=0.01, seed=5)
    pa, pb, pc = (s.at(1.0).left.pos for s in (a, b, c))
    np.testing.assert_array_equal(pa, pb)
    assert not np.allclose(pa, pc) and np.linalg.norm(pa - [0.5, 0, 1]) < 0.06


def test_scripted_rejects_bad_waypoints() -> None:
    with pytest.raises(DeviceError, match="increase"):
        ScriptedWristInput([Waypoint(1.0, None, None), Waypoint(1.0, None, None)])


def test_replay_round_trips_a_file_and_goes_stale(tmp_path: Path) -> None:
    frames = [WristFrame(Pose([0.1 * i, 0, 1], YAW90), None if i == 1 else Pose([0, -0.2, 1], [1, 0, 0, 0]),
                         {"right": Buttons(trigger=0.5, a=True)}, timestamp=5.0 + 0.1 * i) for i in range(3)]
    path = write_wrist_stream(tmp_path / "w.jsonl", frames)
    back = read_wrist_stream(path)
    assert [f.timestamp for f in back] == pytest.approx([5.0, 5.1, 5.2])
    np.testing.assert_allclose(back[2].left.quat, YAW90)
    assert back[1].right is None and back[0].buttons["right"].a
    now = [0.0]
    replay = ReplayWristInput(path, clock=lambda: now[0], stale_after_s=0.25)
    replay.start()
    now[0] = 0.15
    np.testing.assert_allclose(replay.latest().left.pos, [0.1, 0, 1])
    now[0] = 0.3
    assert not replay.latest().stale
    now[0] = 0.6
    assert replay.latest().stale and replay.status().stale


def test_replay_file_errors_name_the_line(tmp_path: Path) -> None:
    path = tmp_path / "bad.jsonl"
    path.write_text('{"format": "typetele.wrist_stream", "version": 1}\n{"t": 0, "left": {"pos": [0, 0]}}\n')
    with pytest.raises(StreamFileError, match=r"bad\.jsonl:2"):
        read_wrist_stream(path)
    path.write_text('{"format": "other"}\n')
    with pytest.raises(StreamFileError, match="not a wrist stream"):
        read_wrist_stream(path)


def test_a_lost_wrist_pose_is_written_as_strict_json_and_replays_as_missing(tmp_path: Path) -> None:
    """A pose that went non-finite (tracking lost) is written as null, never as bare NaN that the reader refuses."""
    import json
    from types import SimpleNamespace

    lost = SimpleNamespace(pos=np.array([np.nan, 0.0, 1.0]), quat=np.array([1.0, 0.0, 0.0, 0.0]))
    frames = [WristFrame(Pose([0, 0, 1], YAW90), None, {}, timestamp=0.0),
              WristFrame(lost, Pose([0, -0.2, 1], [1, 0, 0, 0]), {}, timestamp=0.1)]
    path = write_wrist_stream(tmp_path / "w.jsonl", frames)

    def refuse(name: str) -> None:
        raise AssertionError(f"bare {name} in the stream file")

    for line in path.read_text(encoding="utf-8").splitlines():
        json.loads(line, parse_constant=refuse)
    back = read_wrist_stream(path)
    assert back[1].left is None and back[1].right is not None
    with pytest.raises(StreamFileError, match="timestamp"):
        write_wrist_stream(tmp_path / "bad.jsonl", [WristFrame(None, None, {}, timestamp=float("nan"))])
