"""Entry point of the ``typetele`` command.

Each command group lives in its own module and is attached here; modules import
their heavy dependencies inside the command functions so ``typetele --help`` is fast.
"""

from __future__ import annotations

import typer

from typetele import __version__
from typetele.cli import bench, library, sim_cmds
from typetele.cli.common import OneLineErrorGroup
from typetele.cli.dataset_cmds import app as dataset_app
from typetele.cli.demo_cmds import demo
from typetele.cli.hw_cmds import app as hw_app
from typetele.cli.mapping_cmds import calibrate, map_hands
from typetele.cli.policy_cmds import app as policy_app
from typetele.cli.retrieval_cmds import retrieve
from typetele.cli.station_cmds import robot_station
from typetele.cli.teleop_cmds import teleop, voice

app = typer.Typer(
    name="typetele",
    help="TypeTele: type-guided dexterous teleoperation (simulated by default).",
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,
    cls=OneLineErrorGroup,
)
app.add_typer(library.app, name="library", help="Browse, check and draw the manipulation type library.")
app.add_typer(bench.app, name="bench", help="Benchmarks that print measured numbers.")
app.add_typer(sim_cmds.app, name="sim", help="The simulated bimanual robot and the paper's nine tasks.")
app.add_typer(dataset_app, name="dataset", help="Inspect recorded datasets; make videos of episodes.")
app.add_typer(hw_app, name="hw", help="Real hardware: check devices (doctor), emulate them (emulate).")
app.add_typer(policy_app, name="policy", help="Train iDP3 policies on recorded demonstrations; roll them out.")
app.command("calibrate")(calibrate)
app.command("map")(map_hands)
app.command("retrieve")(retrieve)
app.command("demo")(demo)
app.command("robot-station")(robot_station)
app.command("teleop")(teleop)
app.command("voice")(voice)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"typetele {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version."),
) -> None:
    """TypeTele command line."""


if __name__ == "__main__":
    app()
