"""Damaged stores, made by hand: ``dataset info`` says what is wrong in one line (exit 2); writers refuse them.

And a healthy store with an uncommitted tail (a writer killed mid-episode) shows its committed frames only.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest
from typer.testing import CliRunner

from typetele.cli.main import app
from typetele.record import DatasetError, DatasetReader, EpisodeWriter

from .conftest import H, N, W, make_frame


def _store(path: Path, lengths: tuple[int, ...] = (12, 9)) -> EpisodeWriter:
    writer = EpisodeWriter(path, num_points=N, rgb_shape=(H, W))
    for e, length in enumerate(lengths):
        writer.start_episode()
        for i in range(length):
            writer.add_frame(make_frame(i, episode=e))
        writer.end_episode()
    return writer


def _zarr(path: Path):  # type: ignore[no-untyped-def]
    import zarr

    return zarr.open_group(str(path), mode="r+")


def _truncate(file: Path) -> None:
    data = file.read_bytes()
    file.write_bytes(data[: len(data) // 2])


def _set_attr(path: Path, key: str, value: object) -> None:
    attrs = json.loads((path / ".zattrs").read_text())
    attrs[key] = value
    (path / ".zattrs").write_text(json.dumps(attrs))


DAMAGE: dict[str, tuple[Callable[[Path], None], str]] = {
    "not a store": (lambda p: (shutil.rmtree(p), p.mkdir(), (p / "notes.txt").write_text("x")), "no zarr group"),
    "a plain file": (lambda p: (shutil.rmtree(p), p.write_text("x")), "a file, not a folder"),
    "missing array": (lambda p: shutil.rmtree(p / "data" / "state"), "missing array data/state"),
    "missing image array": (lambda p: shutil.rmtree(p / "data" / "img"), "missing array data/img"),
    "missing episode_ends": (lambda p: shutil.rmtree(p / "meta" / "episode_ends"),
                             "missing array meta/episode_ends"),
    "missing meta group": (lambda p: shutil.rmtree(p / "meta"), "meta/.zgroup is missing"),
    "truncated root attributes": (lambda p: _truncate(p / ".zattrs"), ".zattrs is not valid JSON"),
    "broken .zarray JSON": (lambda p: (p / "data" / "point_cloud" / ".zarray").write_text('{"shape": [21, 64,'),
                            "data/point_cloud/.zarray is not valid JSON"),
    "truncated episode_ends chunk": (lambda p: _truncate(p / "meta" / "episode_ends" / "0"),
                                     "meta/episode_ends is unreadable"),
    "inconsistent lengths": (lambda p: _zarr(p)["data/state"].resize((15, 44)),
                             "data/state holds 15 frames but meta/episode_ends commits 21"),
    "episode_ends not increasing": (lambda p: _zarr(p)["meta/episode_ends"].__setitem__(slice(None), [12, 5]),
                                    "not increasing at entry 1"),
    "fps attribute garbage": (lambda p: _set_attr(p, "fps", "fast"), "attribute fps is 'fast'"),
    "type_ids attribute missing": (lambda p: _set_attr(p, "type_ids", None), "attribute type_ids is None"),
    "other point-cloud size": (lambda p: _set_attr(p, "num_points", 32), "data/point_cloud is (21, 64, 3)"),
    "not a typetele store": (lambda p: _set_attr(p, "format", "other"), "not a TypeTele dataset"),
}


@pytest.mark.parametrize("kind", list(DAMAGE))
def test_dataset_info_names_the_damage_in_one_line(tmp_path: Path, kind: str) -> None:
    path = tmp_path / "d.zarr"
    _store(path)
    damage, expected = DAMAGE[kind]
    damage(path)
    result = CliRunner().invoke(app, ["dataset", "info", str(path), "--json"])
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert result.exit_code == 2, result.output
    assert len(lines) == 1 and "Traceback" not in result.output, result.output
    assert expected in lines[0] and str(path) in lines[0].replace("\n", ""), lines[0]
    with pytest.raises(DatasetError, match=r"damaged|no zarr group|not a TypeTele|pick a new path"):
        EpisodeWriter(path)  # a writer refuses it too, changing nothing


def test_a_writer_refuses_lengths_that_disagree_instead_of_truncating(tmp_path: Path) -> None:
    """A committed episode with rows missing is damage, not a killed writer's tail: nothing is cut."""
    path = tmp_path / "d.zarr"
    _store(path)
    _zarr(path)["data/state"].resize((15, 44))
    with pytest.raises(DatasetError, match="data/state holds 15 frames"):
        EpisodeWriter(path)
    root = _zarr(path)
    assert root["data/img"].shape[0] == 21 and root["data/point_cloud"].shape[0] == 21
    assert list(root["meta/episode_ends"][:]) == [12, 21]


def test_dataset_info_shows_committed_frames_only(tmp_path: Path) -> None:
    """A writer killed mid-episode (never closed) leaves frames past the last end: info leaves them out."""
    path = tmp_path / "d.zarr"
    writer = _store(path)
    writer.start_episode()
    for i in range(20):  # 20 RGB chunks and one point-cloud chunk of 16 reach the disk
        writer.add_frame(make_frame(i, episode=2))
    del writer  # not closed: what SIGKILL leaves
    import zarr

    assert zarr.open_group(str(path), mode="r")["data/img"].shape[0] == 41
    result = CliRunner().invoke(app, ["dataset", "info", str(path), "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output.strip().splitlines()[-1])
    assert summary["num_episodes"] == 2 and summary["num_frames"] == 21
    assert summary["uncommitted_frames"] == 20
    assert {name: a["shape"][0] for name, a in summary["arrays"].items()} == dict.fromkeys(
        ("action", "img", "point_cloud", "state", "timestamp", "type_code"), 21)
    assert "uncommitted: 20 frames" in result.output
    assert DatasetReader(path).num_frames == 21
