"""``typetele demo``: the scripted operator teleoperates a task in simulation; the episodes are recorded."""

from __future__ import annotations

from pathlib import Path

import typer

from typetele.cli.common import err_console, folder_path, positive, print_json, user_errors


def demo(
    task: str = typer.Option("pick_place", "--task", help="Task to run (see `typetele sim tasks list`)."),
    episodes: int = typer.Option(1, "--episodes", min=1, help="Episodes to record (seeds SEED, SEED+1, ...)."),
    out: Path = typer.Option(
        Path("typetele_demo"), "--out", callback=folder_path, help="Folder for the dataset, videos and summary.json."
    ),
    seed: int = typer.Option(0, "--seed", min=0, help="First seed (scene placement and operator)."),
    fps: float = typer.Option(15.0, "--fps", callback=positive, help="Recording rate, frames per simulated second."),
    width: int = typer.Option(640, "--width", min=2, help="Camera image width, px."),
    height: int = typer.Option(480, "--height", min=2, help="Camera image height, px."),
    max_seconds: float = typer.Option(
        None, "--max-seconds", callback=positive, help="Cut each episode after this many simulated s."
    ),
    backend: str = typer.Option("offline", "--backend", help="Retrieval backend: offline or openai."),
    video: bool = typer.Option(True, "--video/--no-video", help="Write an mp4 per episode."),
    json_output: bool = typer.Option(True, "--json/--no-json", help="End with one JSON line of the summary."),
    hand: str = typer.Option("leap", "--hand", help="Robot hand family on both arms: leap or allegro "
                                                   "(a recording holds 16 joints a hand; shadow has 24)."),
) -> None:
    """Retrieve the task's plan, teleoperate it with a scripted operator (headless), record and summarise."""
    with user_errors():
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
        from rich.table import Table

        from typetele.cli.common import console
        from typetele.teleop.demo import DemoConfig, run_demo

        config = DemoConfig(task=task, episodes=episodes, out=out, seed=seed, fps=fps, width=width, height=height,
                            max_seconds=max_seconds, backend=backend, video=video, hand=hand)
        columns = (TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed:.1f}/{task.total:.1f} s"),
                   TimeElapsedColumn())
        with Progress(*columns, console=err_console, transient=True) as bar:
            bars: dict[int, object] = {}

            def progress(k: int, done: float, total: float) -> None:
                if k not in bars:
                    bars[k] = bar.add_task(f"episode {k + 1}/{episodes}", total=total)
                bar.update(bars[k], completed=done)  # type: ignore[arg-type]

            def log(text: str) -> None:
                err_console.print(text, highlight=False, markup=False)

            summary = run_demo(config, progress=progress, log=log)
        table = Table(title=f"typetele demo: {summary.task}")
        for name in ("episode", "seed", "success", "sim s", "frames", "fps", "wall s", "video"):
            table.add_column(name)
        for e in summary.episodes:
            table.add_row(str(e.episode), str(e.seed), "yes" if e.success else "no", f"{e.duration_s:.1f}",
                          str(e.frames), f"{e.fps:.2f}", f"{e.wall_s:.1f}", e.video or "-")
        console.print(table)
        console.print(f"success {summary.success_rate:.0%} ({len(summary.episodes)} episodes); "
                      f"dataset {summary.dataset}", highlight=False, markup=False)
        if json_output:
            print_json(summary.as_dict())
