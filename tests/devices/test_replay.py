import json

import numpy as np
import pytest

from typetele.devices import HandFrame, ReplayInput, StreamFileError, read_stream, synthetic_stream, write_stream


def test_stream_round_trip_keeps_missing_hands(tmp_path):
    frames = synthetic_stream(4)
    frames.append(HandFrame.from_hands(0.05, right=frames[0].tips[1]))
    path = write_stream(tmp_path / "s.jsonl", frames)
    back = read_stream(path)
    assert len(back) == 5
    np.testing.assert_allclose(back[2].tips, frames[2].tips, atol=1e-6)
    assert back[4].valid.tolist() == [False, True] and back[4].hand("left") is None


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", "empty"),
        ('{"format": "other"}\n', "not a hand stream"),
        ('{"format": "typetele.hand_stream", "version": 1}\n{"t": 0, "left": [[0, 0]]}\n', ":2: 'left'"),
        ('{"format": "typetele.hand_stream", "version": 1}\nnot json\n', ":2: not JSON"),
    ],
)
def test_bad_stream_files_name_the_line(tmp_path, text, match):
    path = tmp_path / "bad.jsonl"
    path.write_text(text)
    with pytest.raises(StreamFileError, match=match):
        read_stream(path)


def test_replay_plays_in_real_time_and_goes_stale_at_the_end(tmp_path):
    frames = synthetic_stream(11, rate_hz=10)  # 0 .. 1 s
    now = [50.0]
    replay = ReplayInput(write_stream(tmp_path / "s.jsonl", frames), clock=lambda: now[0], stale_after_s=0.2)
    replay.start()
    now[0] += 0.55
    got = replay.latest()
    assert got is not None
    np.testing.assert_allclose(got.tips, frames[5].tips, atol=1e-6)
    assert not replay.status().stale
    now[0] += 1.0
    np.testing.assert_allclose(replay.latest().tips, frames[-1].tips, atol=1e-6)
    assert replay.status().stale


def test_looping_replay_wraps():
    frames = synthetic_stream(11, rate_hz=10)
    now = [0.0]
    replay = ReplayInput(frames, loop=True, clock=lambda: now[0])
    replay.start()
    now[0] = 1.25
    np.testing.assert_allclose(replay.latest().tips, frames[2].tips)
    assert not replay.status().stale


def _strict(text):
    def refuse(token):
        raise ValueError(f"non-JSON constant {token}")

    return json.loads(text, parse_constant=refuse)


def test_a_lost_finger_round_trips_as_strict_json_and_replays(tmp_path):
    frames = synthetic_stream(3)
    lost = frames[1].tips.copy()
    lost[1, 2] = np.nan  # right middle finger lost
    lost[0, 4, 0] = np.inf  # left little finger: a non-finite reading is no position either
    frames[1] = HandFrame(tips=lost, valid=frames[1].valid, timestamp=frames[1].timestamp)
    path = write_stream(tmp_path / "s.jsonl", frames)
    lines = [_strict(line) for line in path.read_text().splitlines()]  # no bare NaN / Infinity
    assert lines[2]["right"][2] is None and lines[2]["left"][4] is None and lines[2]["right"][1] is not None
    back = read_stream(path)
    assert back[1].valid.tolist() == [True, True]
    assert np.isnan(back[1].tips[1, 2]).all() and np.isnan(back[1].tips[0, 4]).all()
    keep = np.ones((2, 5), dtype=bool)
    keep[1, 2] = keep[0, 4] = False
    np.testing.assert_allclose(back[1].tips[keep], frames[1].tips[keep], atol=1e-6)
    np.testing.assert_allclose(back[2].tips, frames[2].tips, atol=1e-6)
    now = [0.0]
    replay = ReplayInput(path, clock=lambda: now[0])
    replay.start()
    now[0] = back[1].timestamp - back[0].timestamp
    assert np.isnan(replay.latest().tips[1, 2]).all()


def test_streams_with_bare_nan_fingers_still_read_and_others_are_refused(tmp_path):
    """Files written before fingers became null hold a bare NaN there: read as a missing finger."""
    header = '{"format": "typetele.hand_stream", "version": 1}\n'
    row = "[0.1, 0.0, 0.0]"
    path = tmp_path / "old.jsonl"
    path.write_text(header + '{"t": 0, "left": null, "right": [' + ", ".join([row] * 4 + ["[NaN, NaN, NaN]"]) + "]}\n")
    back = read_stream(path)
    assert np.isnan(back[0].tips[1, 4]).all() and back[0].tips[1, 0, 0] == 0.1
    for bad in ("[Infinity, 0, 0]", "[1e400, 0, 0]", "[" + "9" * 400 + ", 0, 0]", '["x", 0, 0]', "[0, 0]"):
        path.write_text(header + '{"t": 0, "right": [' + ", ".join([row] * 4 + [bad]) + "]}\n")
        with pytest.raises(StreamFileError, match=":2: 'right' must be null or 5 fingers"):
            read_stream(path)
    with pytest.raises(StreamFileError, match="t must be finite"):
        write_stream(tmp_path / "t.jsonl", [HandFrame.from_hands(float("nan"), right=synthetic_stream(1)[0].tips[1])])
