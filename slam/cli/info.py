"""`slam info`: what a bag or KITTI folder holds."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from slam.cli.common import (
    ConfigOption,
    GnssTopicOption,
    ImuTopicOption,
    ScanTopicOption,
    console,
    reports_errors,
)
from slam.config import load_config
from slam.config.input import InputConfig
from slam.errors import SlamError
from slam.io.bag_source import BagSource
from slam.io.info import describe
from slam.io.open_source import open_source
from slam.io.source import ALL_KINDS

EXAMPLES = """
[bold]Examples[/]

  slam info run.bag
  slam info part_0.bag part_1.bag          [dim]# a split ROS1 bag[/]
  slam info rosbag2_folder/ --json > info.json
  slam info recording.mcap --scan-topic /ouster/points
  slam info kitti/2011_09_26/2011_09_26_drive_0005_sync
"""


def _render(info: dict[str, Any]) -> None:
    console.print(
        f"[bold]{info['path']}[/]  format [cyan]{info['format']}[/]  duration {info['duration_s']:.3f} s"
    )
    table = Table("topic", "type", "count", "rate (Hz)", header_style="bold")
    for t in info["topics"]:
        rate = "-" if t["rate_hz"] is None else f"{t['rate_hz']:.2f}"
        table.add_row(t["topic"], t["type"], str(t["count"]), rate)
    console.print(table)
    for t in info["topics"]:
        cloud = t.get("cloud")
        if not cloud:
            continue
        if cloud["sampled"] == 0:
            console.print(f"[bold]{t['topic']}[/]: no messages to sample")
            continue
        console.print(f"[bold]{t['topic']}[/] ({cloud['sampled']} scans sampled)")
        if cloud.get("fields"):
            fields = ", ".join(
                f"{f['name']}:{f['type']}" + (f"×{f['count']}" if f["count"] > 1 else "")
                for f in cloud["fields"]
            )
            console.print(f"  fields      {fields}", highlight=False)
        tf = cloud.get("time_field")
        time_text = (
            "none (no per-point time)"
            if tf is None
            else (
                f"{tf['name']} ({tf['driver']}, {tf['unit']}, {'absolute' if tf['absolute'] else 'from sweep start'})"
            )
        )
        console.print(f"  time field  {time_text}", highlight=False)
        p, v = cloud["points"], cloud["valid_points"]
        console.print(
            f"  points/scan min {p['min']}  median {p['median']:.0f}  max {p['max']}"
            f"   valid: min {v['min']}  median {v['median']:.0f}  max {v['max']}",
            highlight=False,
        )


def _check_topics(
    source: BagSource, named: InputConfig, flags: set[str], config: Path | None
) -> None:
    """Every topic that an option or the config names must be in the bag: `info` reads no
    records, so a misspelt topic would otherwise pass unnoticed until `slam run`. One that only
    the config names is reported with the config's key."""
    for kind in ALL_KINDS:
        if getattr(named, f"{kind}_topic") is None:
            continue
        try:
            source.resolve_topic(kind)
        except SlamError as exc:
            if kind in flags:
                raise
            raise SlamError(f"{config}: input.{kind}_topic: {exc}") from exc


@reports_errors
def info(
    paths: Annotated[
        list[Path],
        typer.Argument(
            help="A bag (several files for a split ROS1 bag), a ROS2 bag folder, an .mcap file or a KITTI folder."
        ),
    ],
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON for scripts.")] = False,
    samples: Annotated[
        int, typer.Option(min=1, help="Clouds sampled for the points-per-scan figures.")
    ] = 20,
    config: ConfigOption = None,
    scan_topic: ScanTopicOption = None,
    imu_topic: ImuTopicOption = None,
    gnss_topic: GnssTopicOption = None,
) -> None:
    """Show topics, counts, duration and rates; for point clouds the fields, time field and size.

    For each point-cloud topic, a sample of clouds spread over the recording is decoded: their fields,
    the per-point time field that was recognised (and its unit), and the points per scan.
    """
    cfg = load_config(
        config, input={"scan_topic": scan_topic, "imu_topic": imu_topic, "gnss_topic": gnss_topic}
    )
    flags = {"scan": scan_topic, "imu": imu_topic, "gnss": gnss_topic}
    with open_source(paths, cfg.input) as source:
        if isinstance(source, BagSource):
            _check_topics(source, cfg.input, {k for k, v in flags.items() if v}, config)
        result = describe(source, samples=samples)
    if as_json:
        typer.echo(json.dumps(result, indent=2))
    else:
        _render(result)


info.__doc__ = (info.__doc__ or "") + "\n\n" + EXAMPLES
