"""A recorded store as a LeRobot dataset, format v3.0, written with pyarrow (no ``lerobot`` package needed).

Layout (LeRobot's ``codebase_version`` "v3.0": many episodes per file, episodes located
by metadata)::

    meta/info.json                              schema, fps, path templates, totals
    meta/stats.json                             min, max, mean, std, count, q01 ... q99 per feature
    meta/tasks.parquet                          the task strings (pandas index ``task``) and ``task_index``
    meta/episodes/chunk-000/file-000.parquet    one row per episode: length, tasks, where its rows and
                                                video frames are, and its own stats
    meta/typetele.json                          what LeRobot has no field for: type ids, store metadata
    data/chunk-000/file-000.parquet             one row per frame (a new file past 100 MB, at an episode end)
    videos/observation.images.front/chunk-000/file-000.mp4   every episode's frames in a row, H.264 yuv420p

Per-frame features: ``observation.state`` and ``action`` (float32 [44], named by the
store's fields), ``observation.type_code`` (int16 [left, right], indices into
``meta/typetele.json``'s ``type_ids``, -1 none), ``observation.images.front`` (the RGB,
as video), ``observation.point_cloud`` (float32 [N, 3] m, world frame; optional),
``recorded_timestamp`` (float64, the recorder's clock, s) and LeRobot's own
``timestamp`` (frame_index / fps, float32), ``frame_index``, ``episode_index``, ``index``
and ``task_index`` (int64).

The folder is built beside ``out`` and renamed into place: a killed export leaves none.
"""

from __future__ import annotations

import json
import os
import shutil
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from typetele.record.errors import DatasetError

CODEBASE_VERSION = "v3.0"
ROBOT_TYPE = "typetele_bimanual_kinova_leap"
CHUNKS_SIZE = 1000
DATA_FILES_SIZE_IN_MB = 100
VIDEO_FILES_SIZE_IN_MB = 200
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
IMAGE_KEY = "observation.images.front"
POINT_CLOUD_KEY = "observation.point_cloud"
QUANTILES = {"q01": 0.01, "q10": 0.10, "q50": 0.50, "q90": 0.90, "q99": 0.99}
STAT_NAMES = ("min", "max", "mean", "std", "count", *QUANTILES)


def _stats(values: np.ndarray, axes: tuple[int, ...], keepdims: bool = False) -> dict[str, Any]:
    """LeRobot's statistics of ``values`` over ``axes`` (frames first), as JSON lists; ``count`` is frames."""
    v = np.asarray(values, dtype=np.float64)
    out: dict[str, Any] = {
        "min": v.min(axis=axes, keepdims=keepdims), "max": v.max(axis=axes, keepdims=keepdims),
        "mean": v.mean(axis=axes, keepdims=keepdims), "std": v.std(axis=axes, keepdims=keepdims),
    }
    for name, q in QUANTILES.items():
        out[name] = np.quantile(v, q, axis=axes, keepdims=keepdims)
    result = {k: np.atleast_1d(np.asarray(a)).tolist() for k, a in out.items()}
    result["count"] = [len(v)]
    return {name: result[name] for name in STAT_NAMES}


def _streamed_stats(blocks: Any, channels: int, frames: int, shape: tuple[int, ...],
                    scale: float = 1.0) -> dict[str, Any]:
    """LeRobot's statistics per channel over every value of ``blocks`` ((M, channels) arrays), shaped ``shape``.

    min, max, mean and std are exact; the quantiles come from every 8th value (images and clouds are large).
    """
    lo, hi = np.full(channels, np.inf), np.full(channels, -np.inf)
    s1, s2, count = np.zeros(channels), np.zeros(channels), 0
    sample = []
    for block in blocks:
        b = np.asarray(block, dtype=np.float64).reshape(-1, channels) * scale
        lo, hi = np.minimum(lo, b.min(0)), np.maximum(hi, b.max(0))
        s1 += b.sum(0)
        s2 += (b**2).sum(0)
        count += len(b)
        sample.append(b[::8])
    mean = s1 / count
    values: dict[str, Any] = {"min": lo, "max": hi, "mean": mean,
                              "std": np.sqrt(np.maximum(s2 / count - mean**2, 0.0))}
    pooled = np.concatenate(sample)
    for name, q in QUANTILES.items():
        values[name] = np.quantile(pooled, q, axis=0)
    out = {k: np.asarray(v).reshape(shape).tolist() for k, v in values.items()}
    out["count"] = [frames]
    return {name: out[name] for name in STAT_NAMES}


def _blocks(array: Any, start: int, stop: int, size: int = 64) -> Any:
    for first in range(start, stop, size):
        yield array[first : min(first + size, stop)]


def _fixed_list(values: np.ndarray, pa_type: Any) -> Any:
    """A (T, ...) array as nested fixed-size list arrays of ``pa_type``."""
    import pyarrow as pa

    array = pa.array(np.ascontiguousarray(values).reshape(-1), type=pa_type)
    for size in reversed(values.shape[1:]):
        array = pa.FixedSizeListArray.from_arrays(array, size)
    return array


def task_string(metadata: dict[str, Any]) -> str:
    """The store's task in words: the plan's command, else the task's name, else "teleoperation"."""
    plan = metadata.get("plan")
    if isinstance(plan, dict) and isinstance(plan.get("command"), str) and plan["command"].strip():
        return plan["command"].strip()
    task = metadata.get("task")
    return str(task) if task else "teleoperation"


def _tasks_table(tasks: list[str]) -> Any:
    """``meta/tasks.parquet`` as pandas writes a frame indexed by ``task`` (so ``pd.read_parquet`` restores it)."""
    import pyarrow as pa

    table = pa.table({"task_index": pa.array(range(len(tasks)), pa.int64()), "task": pa.array(tasks, pa.string())})
    pandas_meta = {
        "index_columns": ["task"], "column_indexes": [{"name": None, "field_name": None, "pandas_type": "unicode",
                                                        "numpy_type": "object", "metadata": {"encoding": "UTF-8"}}],
        "columns": [{"name": "task_index", "field_name": "task_index", "pandas_type": "int64", "numpy_type": "int64",
                     "metadata": None},
                    {"name": "task", "field_name": "task", "pandas_type": "unicode", "numpy_type": "object",
                     "metadata": None}],
        "creator": {"library": "pyarrow", "version": pa.__version__}, "pandas_version": "2.2.0",
    }
    return table.replace_schema_metadata({b"pandas": json.dumps(pandas_meta).encode()})


def _write_parquet(table: Any, path: Path) -> None:
    import pyarrow.parquet as pq

    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table, str(path))


def _fps(reader: Any) -> int:
    fps = float(reader.fps)
    if abs(fps - round(fps)) > 1e-6 or round(fps) < 1:
        raise DatasetError(str(reader.path), f"recorded at {fps} fps; a LeRobot dataset needs a whole number of fps")
    return round(fps)


def export_lerobot(store: Path | str, out: Path | str, *, point_cloud: bool = True,
                   log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Write the store's committed episodes to ``out`` as a LeRobot v3.0 dataset; returns a summary.

    Raises:
        DatasetError: the store is damaged or empty, its fps is not whole, or ``out`` is a non-empty folder.
    """
    from typetele.record.reader import DatasetReader

    say = log or (lambda text: None)
    reader = DatasetReader(store)
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise DatasetError(str(out), "exists and is not an empty folder; valid: a new or empty folder to export into")
    if reader.num_episodes == 0:
        raise DatasetError(str(reader.path), "has no committed episode to export")
    fps = _fps(reader)
    build = out.parent / f".{out.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.exporting"
    build.mkdir(parents=True)
    try:
        summary = _write(reader, build, fps, point_cloud, say)
        if out.exists():
            out.rmdir()
        os.replace(build, out)
    except BaseException:
        shutil.rmtree(build, ignore_errors=True)
        raise
    summary["out"] = str(out)
    return summary


def _write(reader: Any, root: Path, fps: int, with_cloud: bool, say: Callable[[str], None]) -> dict[str, Any]:
    import pyarrow as pa

    from typetele.record.video import write_mp4

    meta = reader.metadata
    episodes = reader.episodes()
    total = reader.num_frames
    state_fields = list(meta.get("state_fields") or [f"state_{i}" for i in range(44)])
    action_fields = list(meta.get("action_fields") or state_fields)
    task = task_string(meta)
    has_rgb = reader.has_rgb
    height = width = 0
    if has_rgb:
        height, width = reader._data("img").shape[1:3]
    num_points = int(reader._data("point_cloud").shape[1])
    features: dict[str, Any] = {
        "observation.state": {"dtype": "float32", "shape": [len(state_fields)], "names": state_fields},
        "action": {"dtype": "float32", "shape": [len(action_fields)], "names": action_fields},
        "observation.type_code": {"dtype": "int16", "shape": [2], "names": ["left", "right"]},
    }
    if has_rgb:
        features[IMAGE_KEY] = {
            "dtype": "video", "shape": [height, width, 3], "names": ["height", "width", "channels"],
            "info": {"video.height": height, "video.width": width, "video.codec": "h264", "video.pix_fmt": "yuv420p",
                     "video.is_depth_map": False, "video.fps": fps, "video.channels": 3, "has_audio": False}}
    if with_cloud:
        features[POINT_CLOUD_KEY] = {"dtype": "float32", "shape": [num_points, 3], "names": ["points", "xyz"]}
    features["recorded_timestamp"] = {"dtype": "float64", "shape": [1], "names": None}
    for name, dtype in (("timestamp", "float32"), ("frame_index", "int64"), ("episode_index", "int64"),
                        ("index", "int64"), ("task_index", "int64")):
        features[name] = {"dtype": dtype, "shape": [1], "names": None}

    frame_bytes = 4 * (len(state_fields) + len(action_fields)) + 4 + 8 * 6 + (12 * num_points if with_cloud else 0)
    rows: list[dict[str, Any]] = []
    file_index, file_frames, file_start = 0, 0, 0
    pending: list[Any] = []
    all_stats: dict[str, list[np.ndarray]] = {}
    video_frames = 0
    images = reader._data("img") if has_rgb else None

    def flush() -> None:
        nonlocal file_index, file_frames, pending
        if pending:
            table = pa.concat_tables(pending)
            chunk = file_index // CHUNKS_SIZE
            _write_parquet(table, root / DATA_PATH.format(chunk_index=chunk, file_index=file_index))
            file_index += 1
        file_frames, pending = 0, []

    def video_source() -> Any:
        for ep in episodes:
            for start in range(ep.start, ep.stop, 64):
                yield from images[start : min(start + 64, ep.stop)]  # type: ignore[index]

    for ep in episodes:
        n = len(ep)
        if file_frames and (file_frames + n) * frame_bytes > DATA_FILES_SIZE_IN_MB * 1e6:
            flush()
        if not file_frames:
            file_start = ep.start
        state = np.asarray(ep.array("state"), dtype=np.float32)
        action = np.asarray(ep.array("action"), dtype=np.float32)
        codes = np.asarray(ep.array("type_code"), dtype=np.int16)
        stamps = np.asarray(ep.array("timestamp"), dtype=np.float64)
        frame_index = np.arange(n, dtype=np.int64)
        columns: dict[str, Any] = {
            "observation.state": _fixed_list(state, pa.float32()),
            "action": _fixed_list(action, pa.float32()),
            "observation.type_code": _fixed_list(codes, pa.int16()),
        }
        cloud = None
        if with_cloud:
            cloud = np.asarray(ep.array("point_cloud"), dtype=np.float32)
            columns[POINT_CLOUD_KEY] = _fixed_list(cloud, pa.float32())
        columns["recorded_timestamp"] = pa.array(stamps, pa.float64())
        columns["timestamp"] = pa.array((frame_index / fps).astype(np.float32), pa.float32())
        columns["frame_index"] = pa.array(frame_index, pa.int64())
        columns["episode_index"] = pa.array(np.full(n, ep.index, np.int64), pa.int64())
        columns["index"] = pa.array(np.arange(ep.start, ep.stop, dtype=np.int64), pa.int64())
        columns["task_index"] = pa.array(np.zeros(n, np.int64), pa.int64())
        pending.append(pa.table(columns))
        per_feature = {"observation.state": _stats(state, (0,)), "action": _stats(action, (0,)),
                       "observation.type_code": _stats(codes, (0,)),
                       "recorded_timestamp": _stats(stamps, (0,)),
                       "timestamp": _stats(frame_index / fps, (0,)), "frame_index": _stats(frame_index, (0,)),
                       "episode_index": _stats(np.full(n, ep.index), (0,)),
                       "index": _stats(np.arange(ep.start, ep.stop), (0,)), "task_index": _stats(np.zeros(n), (0,))}
        if cloud is not None:
            per_feature[POINT_CLOUD_KEY] = _streamed_stats([cloud], 3, n, (1, 3))
        if has_rgb:
            per_feature[IMAGE_KEY] = _streamed_stats(_blocks(images, ep.start, ep.stop), 3, n, (3, 1, 1), 1 / 255)
        row: dict[str, Any] = {
            "episode_index": ep.index, "tasks": [task], "length": n,
            "data/chunk_index": file_index // CHUNKS_SIZE, "data/file_index": file_index,
            "dataset_from_index": ep.start, "dataset_to_index": ep.stop,
        }
        if has_rgb:
            row.update({f"videos/{IMAGE_KEY}/chunk_index": 0, f"videos/{IMAGE_KEY}/file_index": 0,
                        f"videos/{IMAGE_KEY}/from_timestamp": video_frames / fps,
                        f"videos/{IMAGE_KEY}/to_timestamp": (video_frames + n) / fps})
            video_frames += n
        row.update({"meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0})
        for feature, stats in per_feature.items():
            for stat, value in stats.items():
                row[f"stats/{feature}/{stat}"] = value
        rows.append(row)
        file_frames += n
        for name, array in (("observation.state", state), ("action", action), ("observation.type_code", codes),
                            ("recorded_timestamp", stamps)):
            all_stats.setdefault(name, []).append(array)
        say(f"episode {ep.index}: {n} frames (data file {file_index}, from row {ep.start - file_start})")
    flush()

    # whole-dataset stats
    stats: dict[str, Any] = {name: _stats(np.concatenate(parts), (0,)) for name, parts in all_stats.items()}
    every = np.arange(total, dtype=np.int64)
    frame_idx = np.concatenate([np.arange(len(ep)) for ep in episodes])
    stats["frame_index"] = _stats(frame_idx, (0,))
    stats["timestamp"] = _stats(frame_idx / fps, (0,))
    stats["episode_index"] = _stats(np.repeat([ep.index for ep in episodes], [len(ep) for ep in episodes]), (0,))
    stats["index"] = _stats(every, (0,))
    stats["task_index"] = _stats(np.zeros(total), (0,))
    if with_cloud:
        stats[POINT_CLOUD_KEY] = _streamed_stats(_blocks(reader._data("point_cloud"), 0, total, 256), 3, total, (1, 3))
    if has_rgb:
        stats[IMAGE_KEY] = _streamed_stats(_blocks(images, 0, total), 3, total, (3, 1, 1), 1 / 255)

    if has_rgb:
        written = write_mp4(video_source(), root / VIDEO_PATH.format(video_key=IMAGE_KEY, chunk_index=0, file_index=0),
                            fps)
        if written != total:
            raise DatasetError(str(reader.path), f"wrote {written} video frames for {total} frames")

    _write_parquet(pa.Table.from_pylist(rows), root / EPISODES_PATH.format(chunk_index=0, file_index=0))
    _write_parquet(_tasks_table([task]), root / "meta" / "tasks.parquet")
    info = {
        "codebase_version": CODEBASE_VERSION, "robot_type": ROBOT_TYPE,
        "total_episodes": len(episodes), "total_frames": total, "total_tasks": 1,
        "chunks_size": CHUNKS_SIZE, "data_files_size_in_mb": DATA_FILES_SIZE_IN_MB,
        "video_files_size_in_mb": VIDEO_FILES_SIZE_IN_MB, "fps": fps,
        "splits": {"train": f"0:{len(episodes)}"}, "data_path": DATA_PATH,
        "video_path": VIDEO_PATH if has_rgb else None, "features": features,
    }
    (root / "meta" / "info.json").write_text(json.dumps(info, indent=4) + "\n", "utf-8")
    (root / "meta" / "stats.json").write_text(json.dumps(stats, indent=4) + "\n", "utf-8")
    extra = {"source": str(reader.path), "type_ids": list(reader.type_ids), "type_code_none": -1,
             "store_metadata": {k: v for k, v in meta.items() if k not in ("state_fields", "action_fields")}}
    (root / "meta" / "typetele.json").write_text(json.dumps(extra, indent=2) + "\n", "utf-8")
    return {"episodes": len(episodes), "frames": total, "fps": fps, "data_files": file_index,
            "video": has_rgb, "point_cloud": with_cloud, "task": task}
