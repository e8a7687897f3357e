"""The `slam` command line: a thin layer over the library."""

from __future__ import annotations

from typing import Annotated

import typer

from slam import __version__
from slam.cli import compare as compare_cmd
from slam.cli import demo as demo_cmd
from slam.cli import evaluate as evaluate_cmd
from slam.cli import export as export_cmd
from slam.cli import filters as filters_cmd
from slam.cli import info as info_cmd
from slam.cli import layers as layers_cmd
from slam.cli import map2d as map2d_cmd
from slam.cli import room as room_cmd
from slam.cli import run as run_cmd
from slam.cli import simulate as simulate_cmd
from slam.cli.common import state

app = typer.Typer(
    name="slam",
    help="Offline LiDAR graph-SLAM for recorded ROS bags, built for solar parks.",
    rich_markup_mode="rich",
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,
    add_completion=False,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"solarslam {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks for bad input.")] = False,
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version.")
    ] = False,
) -> None:
    """Offline LiDAR graph-SLAM for recorded ROS bags, built for solar parks."""
    state.debug = debug


app.command("run")(run_cmd.run)
app.command("demo")(demo_cmd.demo)
app.command("info")(info_cmd.info)
app.command("simulate")(simulate_cmd.simulate)
app.command("evaluate")(evaluate_cmd.evaluate)
app.command("export")(export_cmd.export)
app.command("filters")(filters_cmd.filters)
app.command("compare")(compare_cmd.compare)
app.command("filter")(filters_cmd.filter_bag)
app.command("score-filter")(filters_cmd.score_filter)
app.command("map2d")(map2d_cmd.map2d)
app.command("room")(room_cmd.room)
app.command("layers")(layers_cmd.layers)


def main() -> None:
    app()
