"""Pictures of policy rollouts: a few moments of one rollout's video, and a sheet of a bench's cells.

A rollout video's frames are the camera image beside the point cloud the policy saw
(:func:`typetele.policy.rollout.run_rollouts`). :func:`bench_sheet` draws one row per task
and system of one or more ``bench policy`` results files, in the paper's order: its label
(task, system, successes, which rollout), then :data:`MOMENTS` frames of that rollout from its
first frame to its last, each marked with its time. The rollout shown is the cell's first
success, else its first rollout.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.core.label_font import label_font
from typetele.policy.errors import PolicyError

MOMENTS = 4  # frames per row
ROW_H = 180  # px, height of each moment
LABEL_W = 230  # px, the label column


def moment_indices(frames: int, moments: int = MOMENTS) -> list[int]:
    """Frame indices spread evenly from the first to the last of ``frames`` (fewer when the video is shorter)."""
    if frames <= 0:
        return []
    return sorted({round(i * (frames - 1) / max(1, moments - 1)) for i in range(moments)})


def read_moments(video: Path, moments: int = MOMENTS) -> tuple[list[npt.NDArray[np.uint8]], list[int], float]:
    """The :func:`moment_indices` frames of ``video`` as (H, W, 3) uint8, their indices and the video's fps."""
    import imageio_ffmpeg

    if not video.is_file():
        raise PolicyError(f"rollout video {video} not found")
    count, _ = imageio_ffmpeg.count_frames_and_secs(str(video))
    wanted = moment_indices(count, moments)
    if not wanted:
        raise PolicyError(f"rollout video {video} has no frames")
    reader = imageio_ffmpeg.read_frames(str(video))
    meta = next(reader)
    width, height = meta["size"]
    fps = float(meta.get("fps") or 15.0)
    kept: dict[int, npt.NDArray[np.uint8]] = {}
    try:
        for index, raw in enumerate(reader):  # decoded one at a time: a rollout's video is hundreds of frames
            if index in wanted:
                kept[index] = np.frombuffer(raw, np.uint8).reshape(height, width, 3).copy()
            if index >= wanted[-1]:
                break
    finally:
        reader.close()
    wanted = [i for i in wanted if i in kept]
    return [kept[i] for i in wanted], wanted, fps


def shown_rollout(rollouts: Sequence[Mapping[str, Any]]) -> Mapping[str, Any] | None:
    """The rollout a sheet shows: the first success that has a video, else the first rollout with one."""
    with_video = [r for r in rollouts if r.get("video")]
    return next((r for r in with_video if r.get("success")), with_video[0] if with_video else None)


def locate_video(recorded: str, root: Path, task: str, system: str) -> Path:
    """Find a results file's video: as recorded (relative to where the bench ran), else in its own layout."""
    path = Path(recorded)
    if path.is_file():
        return path
    return root / task / system / "videos" / path.name


def bench_sheet(runs: Sequence[tuple[Mapping[str, Any], Path]], *, moments: int = MOMENTS):
    """A PIL image: one row per task and system with a rollout video, in the paper's order; ``None`` if none has one.

    Args:
        runs: ``(results, root)`` per bench run: its ``results.json`` (``details`` with ``rollouts``) and the
            folder of that file (the bench's ``--out``), to find the videos in. Several runs (one cell each,
            say) make one sheet.
    """
    from PIL import Image, ImageDraw

    from typetele.experiment.report import SYSTEM_ORDER
    from typetele.sim.tasks import TASKS

    def paper_order(item: tuple[Mapping[str, Any], Path]) -> tuple[int, int]:
        detail = item[0]
        task_rank = list(TASKS).index(detail["task"]) if detail["task"] in TASKS else len(TASKS)
        system_rank = SYSTEM_ORDER.index(detail["system"]) if detail["system"] in SYSTEM_ORDER else len(SYSTEM_ORDER)
        return task_rank, system_rank

    cells = sorted(((d, root) for results, root in runs for d in results.get("details", [])), key=paper_order)
    rows: list[tuple[str, list[npt.NDArray[np.uint8]], list[str]]] = []
    for detail, root in cells:
        rollouts = detail.get("rollouts") or []
        shown = shown_rollout(rollouts)
        if shown is None:
            continue
        task, system = detail["task"], detail["system"]
        frames, indices, fps = read_moments(locate_video(shown["video"], root, task, system), moments)
        successes = sum(bool(r.get("success")) for r in rollouts)
        outcome = (f"success at {shown['success_s']:.1f} s" if shown.get("success") and shown.get("success_s")
                   else "no success" if not shown.get("success") else "success")
        title = TASKS[task].title if task in TASKS else task
        label = f"{title}\n{system}\n{successes}/{len(rollouts)} rollouts\nseed {shown['seed']}: {outcome}"
        rows.append((label, frames, [f"{i / fps:.1f} s" for i in indices]))
    if not rows:
        return None
    height, width = rows[0][1][0].shape[:2]
    cell_w = round(width * ROW_H / height)
    sheet = Image.new("RGB", (LABEL_W + moments * cell_w, len(rows) * ROW_H), "white")
    draw = ImageDraw.Draw(sheet)
    font, small = label_font(15), label_font(13)
    for r, (label, frames, times) in enumerate(rows):
        top = r * ROW_H
        draw.multiline_text((8, top + 10), label, fill=(30, 30, 30), font=font, spacing=6)
        for c, (frame, when) in enumerate(zip(frames, times, strict=True)):
            left = LABEL_W + c * cell_w
            sheet.paste(Image.fromarray(frame).resize((cell_w, ROW_H)), (left, top))
            draw.text((left + 6, top + ROW_H - 20), when, fill=(255, 255, 255), font=small)
        draw.line([(0, top + ROW_H - 1), (sheet.width, top + ROW_H - 1)], fill=(200, 200, 200))
    return sheet


def write_bench_sheet(results_files: Path | str | Sequence[Path | str], out: Path | str | None = None) -> Path | None:
    """Draw :func:`bench_sheet` of one or more ``results.json`` to ``out`` (default: ``rollouts.png`` beside the first).

    Returns the PNG written, or ``None`` when no cell has a rollout video.
    """
    import json

    files = [Path(results_files)] if isinstance(results_files, (str, Path)) else [Path(f) for f in results_files]
    if not files:
        raise PolicyError("no bench results to draw; valid: one or more results.json of `typetele bench policy`")
    runs = []
    for results_file in files:
        try:
            results = json.loads(results_file.read_text("utf-8"))
        except (OSError, ValueError) as exc:
            raise PolicyError(f"cannot read the bench results {results_file}: {exc}") from exc
        details = results.get("details") if isinstance(results, dict) else None
        if not isinstance(details, list) or not all(
                isinstance(d, dict) and isinstance(d.get("task"), str) and isinstance(d.get("system"), str)
                and isinstance(d.get("rollouts", []), list) for d in details):
            raise PolicyError(f"{results_file} is not the results.json of `typetele bench policy`: it needs "
                              '"details", a list of {"task", "system", "rollouts"}')
        runs.append((results, results_file.parent))
    sheet = bench_sheet(runs)
    if sheet is None:
        return None
    target = Path(out) if out is not None else files[0].parent / "rollouts.png"
    target.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(target)
    return target
