"""`slam run`: a bag or KITTI folder in; trajectory, map, graph and report out."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Annotated, Any

import typer

from frontends.chain import chain_from_names, split_names
from slam.cli.common import (
    ConfigOption,
    ForceOption,
    GnssTopicOption,
    ImuTopicOption,
    ScanTopicOption,
    console,
    err_console,
    reports_errors,
)
from slam.cli.progress import progress_bars
from slam.config import load_config
from slam.gnss.dropout import GnssDropout
from slam.heap import release_large_blocks, return_freed_heap
from slam.io.extrinsics import resolve_extrinsics
from slam.io.open_source import open_source
from slam.io.output_folder import output
from slam.mapper import Mapper, MapperResult
from slam.outputs.run_outputs import write_outputs
from slam.outputs.run_report import run_report
from slam.sim.meta import apply_meta_defaults

EXAMPLES = """
[bold]Examples[/]

  slam run park.bag --out runs/park/
  slam run park.mcap --out runs/park/ --scan-topic /ouster/points --imu-topic /ouster/imu
  slam run park.bag --out runs/ransac/ --filter ransac_ground --no-gnss
  slam run sim/run.bag --out runs/ends/ --gnss-dropout region:sim/rows.geojson
  slam run park.bag --out runs/outage/ --gnss-dropout time:60-120 --gnss-dropout periodic:90/30
  slam run kitti/2011_09_26/2011_09_26_drive_0005_sync --out runs/kitti/ --config my.yaml
"""


@reports_errors
def run(
    paths: Annotated[
        list[Path],
        typer.Argument(
            help="Bag (ROS1, ROS2 folder, MCAP; several for a split bag) or KITTI folder."
        ),
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the results.")],
    config: ConfigOption = None,
    filters: Annotated[
        str | None,
        typer.Option(
            "--filter",
            "-f",
            help="Pre-filters in order, comma-separated: presets, filter names or filter config files (.yaml).",
        ),
    ] = None,
    gnss: Annotated[
        bool | None,
        typer.Option("--gnss/--no-gnss", help="Use the bag's GNSS fixes (default: config, on)."),
    ] = None,
    gnss_dropout: Annotated[
        list[str] | None,
        typer.Option(
            "--gnss-dropout",
            help="GNSS outage for studies, repeatable: time:A-B, region:F.geojson, keep:F.geojson, periodic:P/D.",
        ),
    ] = None,
    scan_topic: ScanTopicOption = None,
    imu_topic: ImuTopicOption = None,
    gnss_topic: GnssTopicOption = None,
    force: ForceOption = False,
) -> None:
    """Map a recording: KISS-ICP odometry, a GTSAM pose graph with GNSS factors, a map.

    Writes trajectory_tum.txt (optimized), odometry_tum.txt, map.ply, map.json, map_topdown.png,
    graph.g2o, config.yaml (the effective config) and run.json (counts, GNSS use by reason, time per
    stage, real-time factor). Evaluate with `slam evaluate OUT`.
    """
    started = time.perf_counter()
    cfg = load_config(
        config, input={"scan_topic": scan_topic, "imu_topic": imu_topic, "gnss_topic": gnss_topic}
    )
    if gnss is not None:
        cfg.gnss.enabled = gnss
    if gnss_dropout:
        cfg.gnss.dropout = [*cfg.gnss.dropout, *gnss_dropout]
    dropout = GnssDropout.from_specs(cfg.gnss.dropout)
    chain = chain_from_names(split_names(filters)) if filters else None
    extrinsics = resolve_extrinsics(cfg, paths)
    apply_meta_defaults(cfg, paths[0])
    mapper = Mapper(cfg, chain, dropout)
    inputs = [*paths, *([config] if config else []), *_input_files(filters, cfg.gnss.dropout)]
    with (
        output(out, "run", inputs, force) as staging,
        tempfile.TemporaryDirectory(prefix=".submaps-", dir=staging) as spill,
    ):  # the submaps wait on disk until the map is written, then go
        with open_source(paths, cfg.input) as source, progress_bars() as bar:
            front = mapper.front_end(source, bar("mapping"), cfg.gnss.enabled, Path(spill))
        release_large_blocks()  # for the back end only: the pass registers slower with it
        with progress_bars() as bar:  # the bag closed: its index is large for a long drive
            result = mapper.back_end(front, bar("loop closures", "candidates"))
        fmt = front.source_format
        del front  # the IMU's samples and the scans' Hessians: the outputs need none of it
        filters_used = chain.report() if chain is not None else []
        report = run_report(
            paths,
            fmt,
            cfg,
            result,
            filters_used,
            dropout,
            time.perf_counter() - started,
            extrinsics,
        )
        for line in report["warnings"]:
            err_console.print(f"[yellow]warning:[/] {line}", highlight=False, soft_wrap=True)
        return_freed_heap()  # the back end's small blocks: the outputs' large ones are mmapped
        write_outputs(result, cfg, staging, report)
    _print_summary(result, report, out)


def _input_files(filters: str | None, dropout: list[str]) -> list[Path]:
    """The filter configs and GNSS regions the run reads: files its output must not replace."""
    configs = [n for n in split_names(filters or "") if n.endswith((".yaml", ".yml"))]
    regions = [s.split(":", 1)[1] for s in dropout if s.startswith(("region:", "keep:"))]
    return [Path(p) for p in configs + regions]


def _print_summary(result: MapperResult, report: dict[str, Any], out: Path) -> None:
    g = report["gnss"]
    console.print(
        f"mapped {result.counts['nodes']} scans in {report['seconds']['wall_before_outputs']:.1f} s "
        f"({report['scans_per_second']:.1f} scans/s, real-time factor {report['real_time_factor']:.2f}); "
        f"frame {result.frame}; GNSS fixes used {g['used']} of {g['fixes']}; {len(result.submaps)} submaps",
        highlight=False,
    )
    console.print(
        f"wrote {out}/ (trajectory_tum.txt, map.ply, map_topdown.png, run.json, ...)",
        highlight=False,
    )


run.__doc__ = (run.__doc__ or "") + "\n\n" + EXAMPLES
