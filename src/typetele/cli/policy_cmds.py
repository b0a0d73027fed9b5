"""``typetele policy ...``: train an iDP3 policy on a recorded store and roll it out in the simulator.

``typetele policy train`` also runs as torch DDP when launched with ``torchrun``
(``torchrun --nproc_per_node 2 -m typetele.cli.main policy train ...``).
"""

from __future__ import annotations

from pathlib import Path

import typer

from typetele.cli.common import err_console, folder_path, make_app, positive, print_json, seeds_option, wrap_errors

app = make_app()
PRESET_NAMES = ("ci", "cpu", "paper")  # typetele.policy.config.PRESETS, without importing it here
ROTATION_NAMES = ("6d", "rotvec")  # typetele.policy.wrist_rotation.ROTATIONS
EXECUTION_NAMES = ("hold", "interpolate")  # typetele.policy.rollout.EXECUTIONS


def known_execution(value: str) -> str:
    if value not in EXECUTION_NAMES:
        raise typer.BadParameter(f"{value!r} is not one of {', '.join(EXECUTION_NAMES)}")
    return value


EXECUTION_HELP = ("How each frame's action becomes the controllers' target: hold (until the next frame) or "
                  "interpolate (towards the chunk's next action over the frame).")


def _known_preset(value: str | None) -> str | None:
    if value is not None and value not in PRESET_NAMES:
        raise typer.BadParameter(f"{value!r} is not one of {', '.join(PRESET_NAMES)}")
    return value


def _known_rotation(value: str | None) -> str | None:
    if value is not None and value not in ROTATION_NAMES:
        raise typer.BadParameter(f"{value!r} is not one of {', '.join(ROTATION_NAMES)}")
    return value


def _existing_folder(value: Path) -> Path:
    if not value.is_dir():
        raise typer.BadParameter(f"{value} is not a folder; valid: an existing folder")
    return value


def set_threads(threads: int | None) -> None:
    """Use ``threads`` CPU threads for torch (``None``: torch's default, one per core)."""
    if threads is not None:
        import torch

        torch.set_num_threads(threads)


@app.command("train")
@wrap_errors
def train(
    data: Path = typer.Option(..., "--data", callback=_existing_folder, help="A dataset store (a .zarr folder)."),
    out: Path = typer.Option(..., "--out", callback=folder_path, help="Checkpoint folder (resumed if it holds one)."),
    preset: str | None = typer.Option(None, "--preset", callback=_known_preset,
                                      help="ci, cpu or paper (default: paper with CUDA, else cpu)."),
    steps: int | None = typer.Option(None, "--steps", min=1, help="Optimiser steps (overrides the preset's)."),
    batch_size: int | None = typer.Option(None, "--batch-size", min=1, help="Samples per step and process."),
    seed: int | None = typer.Option(None, "--seed", min=0, help="Training seed (default: the preset's)."),
    rotation: str | None = typer.Option(None, "--rotation", callback=_known_rotation,
                                        help="How the network sees the wrists: 6d (default; continuous) or rotvec "
                                             "(the recorded rotation vectors, which flip at a half turn)."),
    resume: bool = typer.Option(True, "--resume/--no-resume", help="Continue from a checkpoint in --out."),
    threads: int | None = typer.Option(None, "--threads", min=1, help="CPU threads for torch (default: all)."),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show a progress bar with the loss."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the summary."),
) -> None:
    """Train an iDP3 policy (PointNet + conditional UNet + DDIM) on a store's demonstrations."""
    from typetele.policy.config import preset as preset_config

    set_threads(threads)
    if preset is None:
        import torch

        preset = "paper" if torch.cuda.is_available() else "cpu"
    config = preset_config(preset)
    changes = {k: v for k, v in (("steps", steps), ("batch_size", batch_size), ("seed", seed), ("rotation", rotation))
               if v is not None}
    if steps is not None:
        changes["epochs"] = None
    config = config.replace(**changes)
    summary = _train_with_bar(data, out, config, resume=resume, bar=progress)
    if summary["world_size"] == 1 or _is_main():
        typer.echo(f"trained {summary['steps']} steps ({summary['start_step']} resumed) in {summary['train_s']:.1f} s "
                   f"({summary['s_per_step']:.3f} s/step, {summary['world_size']} process(es), global batch "
                   f"{summary['global_batch']}); loss {summary['first_loss']} -> {summary['final_loss']}; "
                   f"checkpoint {out}")
        if json_output:
            print_json(summary)


def _is_main() -> bool:
    import os

    return os.environ.get("RANK", "0") == "0"


def _train_with_bar(data: Path, out: Path, config: object, *, resume: bool, bar: bool) -> dict:
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from typetele.policy.train import train_policy

    def log(text: str) -> None:
        err_console.print(text, highlight=False, markup=False)

    if not bar or not _is_main():
        return train_policy(data, out, config, resume=resume, log=log)  # type: ignore[arg-type]
    columns = (TextColumn("training"), BarColumn(), MofNCompleteColumn(), TextColumn("loss {task.fields[loss]}"),
               TimeElapsedColumn(), TimeRemainingColumn())
    with Progress(*columns, console=err_console, transient=False) as progress:
        task = progress.add_task("train", total=None, loss="-")

        def update(done: int, total: int, loss: float) -> None:
            progress.update(task, completed=done, total=total, loss=f"{loss:.4f}")

        return train_policy(data, out, config, resume=resume, progress=update, log=log)  # type: ignore[arg-type]


@app.command("rollout")
@wrap_errors
def rollout(
    checkpoint: Path = typer.Option(..., "--checkpoint", callback=_existing_folder,
                                    help="The --out folder of `typetele policy train`."),
    task: str = typer.Option(..., "--task", help="Task to run (see `typetele sim tasks list`)."),
    seeds: str = typer.Option(..., "--seeds", callback=seeds_option, help="Seeds: 0,1,2 or ranges such as 100-109."),
    video: Path | None = typer.Option(None, "--video", callback=folder_path, help="Folder for one mp4 per rollout."),
    max_seconds: float | None = typer.Option(None, "--max-seconds", callback=positive,
                                             help="Cut each rollout after this many simulated s "
                                                  "(default: 1.5 x the task's time limit)."),
    threads: int | None = typer.Option(None, "--threads", min=1, help="CPU threads for torch (default: all)."),
    execution: str = typer.Option("hold", "--execution", callback=known_execution, help=EXECUTION_HELP),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the results."),
) -> None:
    """Run the policy closed loop in the simulator on each seed; the task's success check decides."""
    from typetele.cli.common import parse_seeds
    from typetele.policy.rollout import run_rollouts

    set_threads(threads)
    report = run_rollouts(checkpoint, task, parse_seeds(seeds), video_dir=video, limit_s=max_seconds,
                          execution=execution, log=lambda text: err_console.print(text, highlight=False, markup=False))
    for r in report["results"]:
        typer.echo(f"seed {r['seed']:>6}: {'success' if r['success'] else 'failed '} {r['duration_s']:6.1f} s "
                   f"simulated, {r['frames']} frames, {r['inferences']} inferences"
                   + (f", video {r['video']}" if r["video"] else ""))
    hz = report["inference_hz"]
    typer.echo(f"{task}: {report['successes']}/{report['rollouts']} successes; inference "
               f"{'-' if hz is None else f'{hz:.1f}'} Hz")
    if json_output:
        print_json(report)


@app.command("replay")
@wrap_errors
def replay(
    data: Path = typer.Option(..., "--data", callback=_existing_folder, help="A dataset store (a .zarr folder)."),
    episode: int = typer.Option(0, "--episode", min=0, help="Episode of the store to play back."),
    seed: int = typer.Option(..., "--seed", min=0, help="The seed the episode was recorded on (the bench's "
                                                         "results.json lists them as demo_seeds)."),
    task: str | None = typer.Option(None, "--task", help="Task (default: the store's)."),
    video: Path | None = typer.Option(None, "--video", callback=folder_path, help="Folder for the replay's mp4."),
    max_seconds: float | None = typer.Option(None, "--max-seconds", callback=positive,
                                             help="Cut the replay after this many simulated s "
                                                  "(default: 1.5 x the task's time limit)."),
    execution: str = typer.Option("hold", "--execution", callback=known_execution, help=EXECUTION_HELP),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the result."),
) -> None:
    """Play a recorded episode's actions back open loop through the rollout's rig, as a rollout runs: does the
    rig do again what the demonstration did? (If not, no policy copying the demonstrations can.)"""
    from typetele.policy.replay import replay_episode

    result = replay_episode(data, episode, seed, task=task, video_dir=video, limit_s=max_seconds,
                            execution=execution)
    outcome = (f"success at {result['success_s']:.1f} s" if result["success"]
               else f"no success in {result['duration_s']:.1f} s")
    shown = f"; video {result['video']}" if result["video"] else ""
    typer.echo(f"{result['task']} episode {episode} ({result['recorded_frames']} frames, {result['recorded_s']:.1f} s "
               f"recorded) replayed on seed {seed} ({execution}): {outcome}{shown}")
    if json_output:
        print_json(result)


@app.command("sheet")
@wrap_errors
def sheet(
    results: list[Path] = typer.Argument(..., help="One or more results.json of `typetele bench policy`."),
    out: Path | None = typer.Option(None, "--out", help="Image to write, .png, .webp or .jpg "
                                                        "(default: rollouts.png beside the first)."),
) -> None:
    """Draw one rollout of each task and system of finished bench runs, in the paper's order: its first success
    (else its first rollout) at four moments, camera beside the point cloud the policy saw."""
    from typetele.policy.sheet import write_bench_sheet

    for path in results:
        if not path.is_file():
            raise typer.BadParameter(f"{path} is not a file; valid: the results.json of `typetele bench policy`")
    written = write_bench_sheet(results, out)
    if written is None:
        err_console.print(f"no rollout in {', '.join(map(str, results))} has a video (a '-' cell, or a run with "
                          "--no-videos)", highlight=False, markup=False, soft_wrap=True)
        raise typer.Exit(1)
    typer.echo(f"rollout sheet: {written}")
