"""``typetele bench ...``: benchmarks. Each prints measured numbers; ``--json`` ends with one JSON line."""

from __future__ import annotations

import typer

from typetele.cli.common import print_json, wrap_errors

app = typer.Typer(no_args_is_help=True)


@app.command("foundation")
@wrap_errors
def foundation(
    repeats: int = typer.Option(20000, help="FK calls to time."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the figures."),
) -> None:
    """Import time, library load time and fingertip FK time of both LEAP hands."""
    from typetele.bench.foundation import run_foundation_bench

    result = run_foundation_bench(repeats=repeats)
    for key, value in result.items():
        typer.echo(f"{key:>32}: {value}")
    if json_output:
        print_json(result)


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
    eval_set: str = typer.Option(None, "--set", help="An evaluation set (JSON Lines); default: the built-in one."),
    backend: str = typer.Option("offline", "--backend", help="offline or openai."),
    verbose: bool = typer.Option(False, "--verbose", "-v", help="Show every failed environment and why."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the figures."),
) -> None:
    """Success rate of type retrieval per kind of environment, and time per command."""
    from typetele.bench.retrieval import run_retrieval_bench

    result = run_retrieval_bench(eval_set=eval_set, backend=backend)
    if verbose:
        for failure in result["failures"]:
            typer.echo(f"FAIL {failure['id']}: {failure['command']}")
            for step in failure["plan"]["steps"]:
                typer.echo(f"    left={step['left']} right={step['right']}  {step['description']}")
            for reason in failure["reasons"]:
                typer.echo(f"    ! {reason}")
    for key, value in result["figures"].items():
        typer.echo(f"{key:>32}: {value}")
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
    for key, value in result.items():
        typer.echo(f"{key:>32}: {value:.4g}")
    if json_output:
        print_json(result)
