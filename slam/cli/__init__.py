"""The `slam` command line: a thin layer over the library."""

from __future__ import annotations

from importlib import import_module
from typing import Annotated

import typer
from click import Command, Context
from typer.core import TyperGroup
from typer.main import get_command_from_info
from typer.models import CommandInfo

import slam.cli.native_threads  # noqa: F401  (before numpy and Open3D load)
from slam import __version__
from slam.cli.common import state

# Command name: (module, function). A command's module is imported when the command is run or
# listed, not at start-up: `slam run` would otherwise load every command's libraries (the
# studies' Dask, the export's rasterio) before it starts.
COMMANDS = {
    "run": ("run", "run"),
    "demo": ("demo", "demo"),
    "info": ("info", "info"),
    "simulate": ("simulate", "simulate"),
    "evaluate": ("evaluate", "evaluate"),
    "export": ("export", "export"),
    "filters": ("filters", "filters"),
    "compare": ("compare", "compare"),
    "filter": ("filters", "filter_bag"),
    "score-filter": ("filters", "score_filter"),
    "map2d": ("map2d", "map2d"),
    "room": ("room", "room"),
    "layers": ("layers", "layers"),
}


class _Commands(TyperGroup):
    """The commands of `COMMANDS`, each built from its module on first use."""

    def list_commands(self, ctx: Context) -> list[str]:
        return list(COMMANDS)

    def get_command(self, ctx: Context, cmd_name: str) -> Command | None:
        if cmd_name not in self.commands and cmd_name in COMMANDS:
            module, function = COMMANDS[cmd_name]
            callback = getattr(import_module(f"slam.cli.{module}"), function)
            self.commands[cmd_name] = get_command_from_info(
                CommandInfo(cmd_name, callback=callback),
                pretty_exceptions_short=app.pretty_exceptions_short,
                rich_markup_mode=self.rich_markup_mode,
            )
        return self.commands.get(cmd_name)


app = typer.Typer(
    name="slam",
    cls=_Commands,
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


def main() -> None:
    app()
