"""``typetele bench ...``: benchmarks. Each prints measured numbers; ``--json`` ends with one JSON line."""

from __future__ import annotations

from pathlib import Path

import typer

from typetele.cli.common import print_json, wrap_errors

app = typer.Typer(no_args_is_help=True)


def _report(result: dict, json_output: bool, *, number_format: str = "") -> None:
    """One aligned line per figure, then (with ``--json``) the figures as one JSON line."""
    for key, value in result.items():
        shown = format(value, number_format) if number_format and isinstance(value, (int, float)) else value
        typer.echo(f"{key:>32}: {shown}")
    if json_output:
        print_json(result)


@app.command("foundation")
@wrap_errors
def foundation(
    repeats: int = typer.Option(20000, help="FK calls to time."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the figures."),
) -> None:
    """Import time, library load time and fingertip FK time of both LEAP hands."""
    from typetele.bench.foundation import run_foundation_bench

    result = run_foundation_bench(repeats=repeats)
    _report(result, json_output)


@app.command("mapping")
@wrap_errors
def mapping(
    frames: int = typer.Option(1000, help="Bimanual frames streamed through both mappers."),
    type_id: str | None = typer.Option(None, "--type", help="Type to map (default: the first with LEAP postures)."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the figures."),
) -> None:
    """The type-guided mapper against the dex-retargeting baseline on one synthetic stream."""
    from typetele.bench.mapping import run_mapping_bench

    result = run_mapping_bench(frames=frames, type_id=type_id)
    for key, value in {**result["details"], **result["figures"]}.items():
        typer.echo(f"{key:>32}: {value}")
    if json_output:
        print_json(result["figures"])


@app.command("retrieval")
@wrap_errors
def retrieval(
    eval_set: str = typer.Option(
        None, "--set", help="A set: a JSON Lines file or builtin/dev/heldout; default: heldout, dev and builtin."
    ),
    backend: str = typer.Option("offline", "--backend", help="offline or openai."),
    ablation: bool = typer.Option(True, "--ablation/--no-ablation", help="Also run the reranker variants."),
    timing: bool = typer.Option(True, "--timing/--no-timing", help="Time commands idle and with a busy core."),
    verbose: bool = typer.Option(False, "--verbose", "-v", help="Show every failed environment and why."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the figures."),
) -> None:
    """Success of type retrieval per kind and style of command (held-out and dev sets), the ablation, and
    ms per command on an idle machine and with one core kept busy."""
    from typetele.bench.retrieval import ablation_lines, run_retrieval_bench

    result = run_retrieval_bench(eval_set=eval_set, backend=backend, ablation=ablation, timing=timing)
    if verbose:
        for failure in result["failures"]:
            typer.echo(f"FAIL {failure['set']} {failure['id']}: {failure['command']}")
            for step in (failure["plan"] or {"steps": []})["steps"]:
                typer.echo(f"    left={step['left']} right={step['right']}  {step['description']}")
            for reason in failure["reasons"]:
                typer.echo(f"    ! {reason}")
    for key, value in result["figures"].items():
        if not key.startswith("ablation_"):
            typer.echo(f"{key:>32}: {value}")
    if result["ablation"]:
        typer.echo("ablation (success %):")
        for line in ablation_lines(result["ablation"]):
            typer.echo(line)
    if json_output:
        print_json(result["figures"])


@app.command("sim")
@wrap_errors
def sim(
    sim_seconds: float = typer.Option(4.0, help="Simulated seconds of the bimanual scene to time."),
    frames: int = typer.Option(10, help="RGB-D frames to render."),
    jitter_seconds: float = typer.Option(3.0, help="Seconds of the arm control thread to measure."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the figures."),
) -> None:
    """Real-time factor of the bimanual scene, RGB-D render time and control-thread jitter."""
    from typetele.bench.sim import run_sim_bench

    result = run_sim_bench(sim_seconds=sim_seconds, frames=frames, jitter_seconds=jitter_seconds)
    _report(result, json_output, number_format=".4g")


@app.command("recording")
@wrap_errors
def recording(
    seconds: float = typer.Option(60.0, help="Length of the recorded episode, s (simulated)."),
    fps: float = typer.Option(15.0, help="Recording rate, frames per second."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the figures."),
) -> None:
    """MB on disk of one episode (640x480 RGB, 4096-point clouds) and frames/s of the sampler and writer."""
    from typetele.bench.recording import run_recording_bench

    result = run_recording_bench(seconds=seconds, fps=fps)
    _report(result, json_output)


@app.command("latency")
@wrap_errors
def latency(
    frames: int = typer.Option(5000, help="Hand-input samples through the session."),
    switch_every: int = typer.Option(250, help="Step the plan (a type switch with blending) every N frames."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the figures."),
) -> None:
    """Software latency from a hand-input sample to the hand command (mapping + controller), p50/p99."""
    from typetele.bench.latency import run_latency_bench

    result = run_latency_bench(frames=frames, switch_every=switch_every)
    _report(result, json_output, number_format=".4g")


@app.command("teleop")
@wrap_errors
def teleop(
    tasks: str = typer.Option("all", "--tasks", help="Comma-separated task names, or 'all' (the paper's nine)."),
    trials: int = typer.Option(20, "--trials", help="Trials per task and system."),
    seed: int = typer.Option(0, "--seed", help="Seed of the first trial; trial k uses seed + k."),
    systems: str = typer.Option("type_guided,retargeting", "--systems", help="Comma-separated systems to run."),
    workers: int | None = typer.Option(None, "--workers", help="Processes (default: one per CPU core)."),
    out: Path = typer.Option(Path("out/bench_teleop"), "--out", help="Folder for the table, chart and frames."),
    frames: bool = typer.Option(True, "--frames/--no-frames", help="Render a frame of each failure kind."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line: {\"results\": [...]}."),
) -> None:
    """The paper's teleoperation experiment (Table 1) in simulation: type-guided against retargeting."""
    from typetele.experiment.runner import ExperimentConfig, run_experiment
    from typetele.sim.tasks import TASKS

    names = list(TASKS) if tasks.strip() == "all" else [t.strip() for t in tasks.split(",") if t.strip()]
    config = ExperimentConfig(tasks=names, trials=trials, seed=seed,
                              systems=[s.strip() for s in systems.split(",") if s.strip()], workers=workers, out=out)
    report = run_experiment(config, log=lambda text: typer.echo(text, err=True))
    from typetele.experiment.report import markdown_table

    typer.echo(markdown_table(report["results"], titles={t: TASKS[t].title for t in names}))
    typer.echo(f"\n{len(report['trials'])} trials in {report['wall_s']:.0f} s wall on {report['workers']} process(es)")
    for name, path in report["files"].items():
        typer.echo(f"{name}: {', '.join(path) if isinstance(path, list) else path}")
    if json_output:
        print_json({"results": [{k: r[k] for k in ("task", "system", "success_rate", "t_all_s", "t_single_s",
                                                     "trials")} for r in report["results"]]})
