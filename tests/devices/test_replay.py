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
