"""``typetele dataset ...``: inspect recorded datasets and make videos of their episodes."""

from __future__ import annotations

from pathlib import Path

import typer

from typetele.cli.common import file_path, positive, print_json, wrap_errors

app = typer.Typer(no_args_is_help=True)


@app.command("info")
@wrap_errors
def info(
    path: Path = typer.Argument(..., help="A dataset store (a .zarr folder)."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the summary."),
) -> None:
    """Episodes, frames, arrays and metadata of a dataset (committed episodes only)."""
    from typetele.record.reader import DatasetReader

    summary = DatasetReader(path).info()
    meta = summary["metadata"]
    typer.echo(f"{summary['path']}: {summary['num_episodes']} episodes, {summary['num_frames']} frames, "
               f"{summary['disk_mb']} MB, {meta['fps']} fps, library {meta.get('library_version')}")
    typer.echo(f"type ids: {', '.join(meta.get('type_ids', [])) or '(none)'}")
    if summary["uncommitted_frames"]:
        typer.echo(f"uncommitted: {summary['uncommitted_frames']} frames past the last episode (an episode "
                   "never committed; the next writer drops them)")
    for name, array in summary["arrays"].items():
        typer.echo(f"  data/{name:<12} {tuple(array['shape'])} {array['dtype']}")
    for episode in summary["episodes"]:
        typer.echo(f"  episode {episode['index']:>3}: {episode['frames']:>6} frames, {episode['duration_s']:.2f} s")
    if json_output:
        print_json(summary)


@app.command("view")
@wrap_errors
def view(
    path: Path = typer.Argument(..., help="A dataset store (a .zarr folder)."),
    episode: int = typer.Option(0, "--episode", help="Episode index (negative counts from the end)."),
    out: Path = typer.Option(..., "--out", callback=file_path, help="The .mp4 file to write."),
    fps: float | None = typer.Option(None, callback=positive, help="Video frame rate (default: the recording's)."),
) -> None:
    """Write one episode's RGB frames as an mp4 video."""
    from typetele.record.video import write_episode_video

    written = write_episode_video(path, episode, out, fps=fps)
    typer.echo(f"wrote {written}")
