"""``typetele sim ...``: the simulated bimanual robot and the paper's tasks."""

from __future__ import annotations

from pathlib import Path

import typer

from typetele.cli.common import file_path, make_app, parse_seeds, print_json, seeds_option, wrap_errors

app = make_app()
tasks_app = make_app()
app.add_typer(tasks_app, name="tasks", help="The nine tasks of the paper.")


@tasks_app.command("list")
@wrap_errors
def list_tasks(json_output: bool = typer.Option(False, "--json", help="Print one JSON list.")) -> None:
    """Names, titles, descriptions and manipulation types of the tasks."""
    from typetele.sim.tasks import TASKS

    infos = [cls().info() for cls in TASKS.values()]
    if json_output:
        print_json(infos)
        return
    for info in infos:
        typer.echo(f"{info['name']:>14}  {info['title']}: {info['description']}")


@app.command("render")
@wrap_errors
def render(
    task: str = typer.Argument(..., help="Task name (see `typetele sim tasks list`), or 'scene' for the bare robot."),
    out: Path = typer.Option(..., "--out", callback=file_path, help="PNG file to write."),
    seed: int = typer.Option(0, min=0, help="Placement seed."),
    depth: bool = typer.Option(False, help="Also write the depth image next to it (<out>_depth.png)."),
    solved: bool = typer.Option(False, "--solved", help="Render the end of the scripted solution instead."),
) -> None:
    """Render the L515 view of a task scene at its start (or, with --solved, after its scripted solution)."""
    import numpy as np

    from typetele.sim.camera import SimCamera
    from typetele.sim.tasks import make_task
    from typetele.sim.world import World

    chosen = None if task == "scene" else make_task(task)
    if solved and chosen is not None:
        from typetele.sim.scripted import ScriptedRunner

        runner = ScriptedRunner(chosen)
        result = runner.run(seed)
        world = runner.world
        typer.echo(f"{task} seed {seed}: {'success' if result.success else 'FAILED'}")
    else:
        world = World.create(extras=chosen.build if chosen else None)
        if chosen is not None:
            rng = np.random.default_rng(seed)
            world.reset(settle=lambda m, d: chosen.reset(m, d, rng))
        world.step(50)
    camera = SimCamera(world.model, world.data)
    frame = camera.read()
    camera.close()
    from PIL import Image

    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(frame.rgb).save(out)
    typer.echo(f"wrote {out}")
    if depth:
        d = frame.depth
        scaled = np.where(d > 0, 255 * (1 - (d - d[d > 0].min()) / max(np.ptp(d[d > 0]), 1e-6)), 0).astype(np.uint8)
        path = out.with_name(out.stem + "_depth.png")
        Image.fromarray(scaled).save(path)
        typer.echo(f"wrote {path}")


@app.command("run")
@wrap_errors
def run(
    task: str = typer.Argument(..., help="Task name."),
    seeds: str = typer.Option(
        "0,1,2", callback=seeds_option, help="Placement seeds: comma-separated (0,1,2) or a range (0-9)."
    ),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line."),
) -> None:
    """Play a task's scripted solution through the control stack and report success per seed."""
    from typetele.sim.scripted import ScriptedRunner
    from typetele.sim.tasks import make_task

    runner = ScriptedRunner(make_task(task))
    results = []
    for seed in parse_seeds(seeds):
        result = runner.run(seed)
        results.append({"seed": seed, "success": bool(result.success), "sim_time": round(result.sim_time, 2)})
        verdict = "success" if result.success else "FAILED"
        typer.echo(f"{task} seed {seed}: {verdict} ({result.sim_time:.1f} s simulated)")
    if json_output:
        print_json(results)
