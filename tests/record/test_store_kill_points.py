"""A writer SIGKILLed at every filesystem write leaves no store or one that opens, whole, and takes episodes.

A real child process (forked by ``kill_server.py``) creates a store, or repairs and
appends to an existing one, recording one episode; it is killed at write 1, 2, ... of
that run (each file write also once torn: its ``*.partial`` temporary file left
half-written). After each kill the next run must find either nothing at the path
(creation only) or a store that opens, holds its earlier episodes intact plus at
most the killed run's whole episode, and appends.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from typetele.record import DatasetReader, EpisodeWriter
from typetele.record.store import BUILD_SUFFIX

from .conftest import H, N, W, make_frame

SERVER = Path(__file__).with_name("kill_server.py")
FRAMES = 2  # per episode, as kill_server.py records


class _Server:
    def __init__(self) -> None:
        self.process = subprocess.Popen([sys.executable, str(SERVER)], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, text=True)

    def run(self, kill_at: int, mode: str, scenario: str, path: Path) -> dict:
        assert self.process.stdin is not None and self.process.stdout is not None
        self.process.stdin.write(f"{kill_at} {mode} {scenario} {path}\n")
        self.process.stdin.flush()
        line = self.process.stdout.readline()
        assert line, "the kill server died"
        return json.loads(line)

    def close(self) -> None:
        assert self.process.stdin is not None
        self.process.stdin.close()
        self.process.wait(timeout=30)


@pytest.fixture
def server():
    srv = _Server()
    yield srv
    srv.close()


def _writer(path: Path) -> EpisodeWriter:
    return EpisodeWriter(path, num_points=N, rgb_shape=(H, W), rgb_codec="lossless")


def _check_episode(reader: DatasetReader, index: int, episode: int) -> None:
    ep = reader.episode(index)
    assert len(ep) == FRAMES
    np.testing.assert_array_equal(ep.array("state")[:, 0], 1000 * episode + np.arange(FRAMES))
    np.testing.assert_array_equal(reader.frame(index, 1).rgb, make_frame(1, episode=episode).rgb)


def _reopen_and_append(path: Path, earlier: int) -> str:
    """What the next run finds ("nothing" or "store"), after checking it appends a whole episode.

    ``earlier``: episodes (0, 1, ...) committed before the killed run, which added episode ``earlier``.
    """
    found = "store" if path.exists() else "nothing"
    before = DatasetReader(path).num_episodes if found == "store" else 0
    assert before in (earlier, earlier + 1) and (found == "store" or earlier == 0)
    writer = _writer(path)
    writer.start_episode()
    for i in range(FRAMES):
        writer.add_frame(make_frame(i, episode=7))
    assert writer.end_episode() == before
    reader = DatasetReader(path)
    assert reader.num_episodes == before + 1 and reader.num_frames == FRAMES * (before + 1)
    assert reader.uncommitted_frames == 0
    for e in range(before):
        _check_episode(reader, e, e)
    _check_episode(reader, before, 7)
    assert not list(path.rglob("*.partial"))
    assert not list(path.parent.glob(f".*{BUILD_SUFFIX}")), "an abandoned build was left"
    return found


def _kill_at_every_write(server: _Server, root: Path, scenario: str, prepare: Callable[[Path], None],
                         earlier: int) -> dict[str, int]:
    """Kill the scenario at each write point; returns how often the next run found nothing / a store."""
    complete = root / "complete" / "d.zarr"
    prepare(complete)
    answer = server.run(0, "before", scenario, complete)
    assert "error" not in answer and answer["signal"] is None, answer
    writes = answer["writes"]
    assert sum(w.startswith("set") for w in writes) > 20
    assert _reopen_and_append(complete, earlier) == "store"

    points = [(n, "before") for n in range(1, len(writes) + 1)]
    points += [(n, "torn") for n, w in enumerate(writes, start=1) if w.startswith("set")]
    outcomes = {"nothing": 0, "store": 0, "writes": len(writes), "points": len(points)}
    failures = []
    for n, mode in points:
        path = root / f"{mode}{n}" / "d.zarr"
        prepare(path)
        answer = server.run(n, mode, scenario, path)
        assert answer.get("signal") == signal.SIGKILL and "killed_at" in answer, (n, mode, answer)
        try:
            outcomes[_reopen_and_append(path, earlier)] += 1
        except Exception as exc:  # collected: the message lists every kill point that fails
            failures.append(f"{mode} write {n} ({answer['killed_at']}): {type(exc).__name__}: {exc}")
    print(f"{scenario}: kill points {len(points) - len(failures)}/{len(points)} reopen ({len(writes)} writes; "
          f"the next run found nothing {outcomes['nothing']}, a store {outcomes['store']})")
    assert not failures, f"{len(failures)}/{len(points)} kill points fail:\n" + "\n".join(failures[:10])
    return outcomes


def test_a_kill_at_any_write_of_creation_or_first_commit_leaves_nothing_or_a_store_that_opens(
        tmp_path: Path, server: _Server) -> None:
    outcomes = _kill_at_every_write(server, tmp_path, "create", lambda path: None, earlier=0)
    assert outcomes["writes"] > 60  # the skeleton's ~50 writes, the rename, the episode's ~26
    assert outcomes["nothing"] > 0 and outcomes["store"] > 0


def test_a_kill_at_any_write_of_repair_or_append_keeps_the_committed_episodes(
        tmp_path: Path, server: _Server) -> None:
    """The store holds a committed episode and a killed episode's tail, which the writer first truncates."""

    def prepare(path: Path) -> None:
        writer = _writer(path)
        writer.start_episode()
        for i in range(FRAMES):
            writer.add_frame(make_frame(i, episode=0))
        writer.end_episode()
        writer.start_episode()
        for i in range(3):
            writer.add_frame(make_frame(i, episode=5))  # never committed: what a SIGKILL leaves

    outcomes = _kill_at_every_write(server, tmp_path, "append", prepare, earlier=1)
    assert outcomes["nothing"] == 0
