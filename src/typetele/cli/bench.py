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
