"""`slam compare`: a study (bags x pre-filters x GNSS scenarios) on Dask, with tables and plots."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from slam.cli.common import console, err_console, reports_errors
from slam.io.output_folder import check_output
from slam.study.plots import plot_study
from slam.study.runner import run_study
from slam.study.spec import load_spec
from slam.study.tables import write_tables

EXAMPLES = """
[bold]Examples[/]

  slam compare configs/studies/thesis.yaml --out studies/thesis/
  slam compare configs/studies/gnss_dropout.yaml --out studies/dropout/ --workers 2
  slam compare my_parks.yaml --out studies/parks/ --scheduler tcp://10.0.0.5:8786

[bold]A spec[/] (relative paths from the spec's folder; see configs/studies/):

  name: filters on the park bags
  bags:
    - {path: /data/parks/}                          [dim]# every bag in the folder[/]
    - {name: row_low, simulate: ../simulator/row_low.yaml, seconds: 60}
  seeds: [1, 2]                                    [dim]# simulated bags only[/]
  filters: [none, min_height, ransac_ground, panel_pole]
  gnss:
    - none
    - all
    - {name: row_ends, outside: rows}              [dim]# GNSS only outside the rows[/]
    - {name: outage, outages: [10, 20, 40], outage_start: 30}
    - {name: periodic, periodic: 60/20}
"""


@reports_errors
def compare(
    spec_file: Annotated[Path, typer.Argument(metavar="SPEC.yaml", help="The study spec.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the study.")],
    scheduler: Annotated[
        str | None,
        typer.Option(
            help="An existing Dask scheduler, e.g. tcp://host:8786 (its workers must see the same "
            "files and have solarslam installed). Default: a local cluster."
        ),
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option(min=1, help="Worker processes of the local cluster (default: one per core)."),
    ] = None,
    cache: Annotated[
        Path | None,
        typer.Option(help="Front-end cache folder, to share between studies (default: DIR/cache)."),
    ] = None,
) -> None:
    """Run every cell of a study (bag x pre-filter x GNSS scenario: mapper, then evaluation) on
    Dask. Pre-filtered, registered scans are cached by the content hash of bag, filter and
    odometry config, so another GNSS scenario does not redo scan matching. A failed cell is
    recorded and does not stop the others; running the same command again skips finished cells.

    Writes DIR/results.csv, results.md (one row per cell), summary.md (variants ranked; error
    against outage length), metric_by_variant.png, error_vs_outage.png, trajectories_BAG.png, and
    per cell DIR/cells/ID/ (a `slam run` folder with metrics.json).
    """
    spec = load_spec(spec_file)
    check_output(out, "compare", [spec_file], forceable=False)
    result = run_study(spec, out, scheduler, workers, console, cache)
    tables = write_tables(result.rows, out, spec.name)
    figures = plot_study(result.rows, out / "cells", out)
    done = len(result.rows) - len(result.failed)
    console.print(
        f"{len(result.rows)} cells: {done} done ({result.skipped} from an earlier run), "
        f"{len(result.failed)} failed, in {result.seconds:.0f} s",
        highlight=False,
    )
    for cell in result.failed:
        row = next(r for r in result.rows if r["cell"] == cell)
        err_console.print(f"[red]failed[/] {cell}: {row['error']}", highlight=False, soft_wrap=True)
    console.print(
        f"wrote {', '.join(p.name for p in tables)} and {len(figures)} plots to {out}/",
        highlight=False,
    )
    if result.failed:
        raise typer.Exit(1)


compare.__doc__ = (compare.__doc__ or "") + "\n\n" + EXAMPLES
