"""``typetele dataset ...``: inspect recorded datasets, make videos of their episodes, export them."""

from __future__ import annotations

from pathlib import Path

import typer

from typetele.cli.common import file_path, folder_path, one_of, positive, print_json, wrap_errors

VIEWS = ("both", "rgb", "cloud")  # typetele.record.video.VIEWS, without importing the recorder here


def _known_view(value: str | None) -> str | None:
    return value if value is None else one_of(*VIEWS)(value)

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
    view: str | None = typer.Option(None, "--view", callback=_known_view,
                                    help="both (RGB beside the point cloud; the default), rgb, or cloud (the "
                                         "default without RGB)."),
) -> None:
    """Write one episode as an mp4 video: its RGB frames beside pictures of its recorded point clouds."""
    from typetele.record.video import write_episode_video

    written = write_episode_video(path, episode, out, fps=fps, view=view)
    typer.echo(f"wrote {written}")


EXPORT_FORMATS = ("lerobot",)


@app.command("export")
@wrap_errors
def export(
    path: Path = typer.Argument(..., help="A dataset store (a .zarr folder)."),
    format_name: str = typer.Option("lerobot", "--format", callback=one_of(*EXPORT_FORMATS),
                                    help="Format to write: lerobot (LeRobot dataset v3.0)."),
    out: Path = typer.Option(..., "--out", callback=folder_path, help="A new (or empty) folder to write."),
    point_cloud: bool = typer.Option(True, "--point-cloud/--no-point-cloud",
                                     help="Include the point clouds as the observation.point_cloud column."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the summary."),
) -> None:
    """Export the committed episodes to another format: LeRobot v3.0 (parquet, mp4, stats, tasks, episodes)."""
    from typetele.export.lerobot import export_lerobot

    summary = export_lerobot(path, out, point_cloud=point_cloud)
    typer.echo(f"wrote {summary['out']}: LeRobot v3.0, {summary['episodes']} episodes, {summary['frames']} frames "
               f"at {summary['fps']} fps, task {summary['task']!r}"
               + (", with point clouds" if summary["point_cloud"] else ""))
    if json_output:
        print_json(summary)
