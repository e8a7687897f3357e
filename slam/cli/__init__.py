"""The `slam` command line: a thin layer over the library."""

from __future__ import annotations

import importlib
from typing import Annotated, Any

import click
import typer
from typer.core import TyperGroup

from slam import __version__
from slam.cli.common import state

# Each command's module, imported only when the command runs (or `slam --help` lists it): a
# short `slam simulate` does not wait for the mapper, the studies and their plotting to load.
COMMANDS = {
    "run": ("slam.cli.run", "run"),
    "demo": ("slam.cli.demo", "demo"),
    "info": ("slam.cli.info", "info"),
    "simulate": ("slam.cli.simulate", "simulate"),
    "evaluate": ("slam.cli.evaluate", "evaluate"),
    "export": ("slam.cli.export", "export"),
    "filters": ("slam.cli.filters", "filters"),
    "compare": ("slam.cli.compare", "compare"),
    "filter": ("slam.cli.filters", "filter_bag"),
    "score-filter": ("slam.cli.filters", "score_filter"),
    "map2d": ("slam.cli.map2d", "map2d"),
    "room": ("slam.cli.room", "room"),
    "layers": ("slam.cli.layers", "layers"),
}
SETTINGS: dict[str, Any] = {
    "rich_markup_mode": "rich",
    "pretty_exceptions_show_locals": False,
    "add_completion": False,
}


class _LazyCommands(TyperGroup):
    """The root group: lists COMMANDS and builds each from its module on first use."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return [*super().list_commands(ctx), *COMMANDS]

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in COMMANDS:
            return super().get_command(ctx, cmd_name)
        module, function = COMMANDS[cmd_name]
        single = typer.Typer(**SETTINGS)
        single.command(cmd_name)(getattr(importlib.import_module(module), function))
        return typer.main.get_command(single)


app = typer.Typer(
    name="slam",
    help="Offline LiDAR graph-SLAM for recorded ROS bags, built for solar parks.",
    cls=_LazyCommands,
    no_args_is_help=True,
    **SETTINGS,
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


def main() -> None:
    app()
