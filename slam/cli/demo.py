"""`slam demo`: the main job end to end on a drive simulated here, for a new user."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from slam.cli import evaluate as evaluate_cmd
from slam.cli import run as run_cmd
from slam.cli import simulate as simulate_cmd
from slam.cli.common import ForceOption, console, reports_errors
from slam.io.output_folder import output

DEMO_PRESET = Path(__file__).resolve().parents[2] / "configs" / "simulator" / "demo.yaml"


@reports_errors
def demo(
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Folder for everything the demo writes.")
    ] = Path("demo_out"),
    seconds: Annotated[
        float | None, typer.Option(min=5, help="Simulate only this long (default: the whole row).")
    ] = None,
    force: ForceOption = False,
) -> None:
    """Simulate a drive through a solar park, map it with GNSS only at the row ends, and evaluate
    the map's trajectory against the simulator's truth.

    Writes OUT/sim/ (bag, truth, rows.geojson), OUT/run/ (trajectory, map, run.json) and OUT/eval/
    (metrics.json, report.md, plots).
    """
    with output(out, "demo", force=force, kind="in_place"):
        sim, run_dir, eval_dir = out / "sim", out / "run", out / "eval"
        console.rule("1/3  simulate a drive (configs/simulator/demo.yaml)")
        simulate_cmd.simulate(sim, seconds=seconds, config=DEMO_PRESET)
        bag = next(p for p in (sim / "run.bag", sim / "run") if p.exists())
        console.rule("2/3  map it with GNSS only at the row ends")
        run_cmd.run([bag], run_dir, gnss_dropout=[f"region:{sim / 'rows.geojson'}"])
        console.rule("3/3  evaluate against the simulator's truth")
        evaluate_cmd.evaluate([run_dir], eval_dir, align="none")
    report = json.loads((run_dir / "run.json").read_text())
    used, fixes = report["gnss"]["used"], report["gnss"]["fixes"]
    console.print(
        f"\nGNSS fixes used: {used} of {fixes} (the rest fall inside the rows, dropped on purpose)\n"
        f"map:        {run_dir / 'map.ply'}  (open with Open3D, CloudCompare)\n"
        f"picture:    {run_dir / 'map_topdown.png'}\n"
        f"trajectory: {run_dir / 'trajectory_tum.txt'}  (evo_traj tum ... works too)\n"
        f"report:     {eval_dir / 'report.md'} and plots in {eval_dir}/",
        highlight=False,
    )
