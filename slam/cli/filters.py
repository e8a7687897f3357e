"""`slam filters`, `slam filter` and `slam score-filter`: pre-filters listed, applied to a bag,
and scored on labels."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.table import Table

from frontends.chain import FilterChain, build_chain, presets, split_names
from frontends.class_labels import semantic_kitti_classes, simulator_labels
from frontends.registry import available
from frontends.scoring import score
from slam.cli.common import ForceOption, ScanTopicOption, console, reports_errors
from slam.cli.progress import progress_bar
from slam.config.input import InputConfig
from slam.errors import SlamError
from slam.io.bag_source import BagSource, decode_imu
from slam.io.extrinsics import mounted_input
from slam.io.gravity import GravityTracker, attach_gravity
from slam.io.kitti import KittiSource
from slam.io.open_source import open_source
from slam.io.output_folder import output
from slam.io.pointcloud2 import subset_cloud
from slam.io.records import Scan
from slam.io.rewriter import rewrite_bag
from slam.io.scan_decoding import decode_pointcloud2

FilterOption = Annotated[
    str | None,
    typer.Option("--filter", "-f", help="Filters in order, comma-separated (see `slam filters`)."),
]
FilterConfigOption = Annotated[
    Path | None,
    typer.Option(
        "--config",
        "-c",
        help="Filter parameters: a YAML file or a preset name in configs/filters/.",
    ),
]


def _chain(names: str | None, config: Path | None) -> FilterChain:
    chosen = split_names(names) if names else None
    if not chosen and config is None:
        raise SlamError("name the filters with --filter, or a preset with --config")
    chain = build_chain(chosen, config)
    if not chain.filters:
        raise SlamError(f"{config}: the filter list is empty")
    return chain


def _print_report(chain: FilterChain) -> None:
    table = Table("filter", "ms per scan", "kept", header_style="bold")
    for row in chain.report():
        table.add_row(row["filter"], f"{row['ms_per_scan']:.2f}", f"{row['kept_fraction']:.1%}")
    console.print(table)


@reports_errors
def filters() -> None:
    """List the filters (built-in and plug-ins) with their parameters, and the presets.

    [bold]Example[/]

      slam filters
    """
    table = Table("filter", "parameter", "default", "meaning", header_style="bold")
    for name, cls in sorted(available().items()):
        fields = cls.Config.model_fields
        if not fields:
            table.add_row(name, "-", "", (cls.__doc__ or "").strip().splitlines()[0])
        for i, (key, info) in enumerate(fields.items()):
            default = "required" if info.is_required() else repr(info.default)
            table.add_row(name if i == 0 else "", key, default, info.description or "")
    console.print(table)
    console.print(f"presets ({Path('configs/filters')}): {', '.join(presets())}", highlight=False)


@reports_errors
def filter_bag(
    bag_in: Annotated[Path, typer.Argument(help="Input bag (ROS1 .bag, ROS2 folder or .mcap).")],
    bag_out: Annotated[
        Path, typer.Argument(help="Output bag, same format; written only when complete.")
    ],
    names: FilterOption = None,
    config: FilterConfigOption = None,
    scan_topic: ScanTopicOption = None,
    force: ForceOption = False,
) -> None:
    """Rewrite a bag with its point clouds filtered; every other message and every timestamp
    unchanged, surviving points keep all their fields, clouds keep their header.

    [bold]Examples[/]

      slam filter run.bag run_ground.bag --filter ransac_ground
      slam filter run.bag run_pp.bag --config panel_pole
      slam filter run/ run_f/ --filter crop,voxel --config my_filters.yaml
    """
    chain = _chain(names, config)
    inputs = [bag_in, *([config] if config is not None and config.exists() else [])]
    with (
        output(bag_out, "filter", inputs, force, kind="path") as staging,
        # the mounting is read only once the output is known not to be the input
        BagSource([bag_in], mounted_input(InputConfig(scan_topic=scan_topic), [bag_in])) as source,
    ):
        input_config = source.config
        topic = source.resolve_topic("scan")  # rewrite_bag insists on a PointCloud2 topic
        typestore = source.typestore
        where = f"{bag_in}: topic '{topic}'"

        gravity = GravityTracker(input_config)
        imu_topic = source.resolve_topic("imu", required=False)
        observe = {imu_topic: lambda m: gravity.add(decode_imu(m))} if imu_topic else {}

        def replace(msg: Any) -> Any:
            scan = decode_pointcloud2(msg, input_config, where)
            scan.gravity = gravity.at(scan.stamp)
            keep = chain(scan)
            return subset_cloud(typestore, msg, scan.source_index[keep], where)

        total = sum(t.count for t in source.topics())
        with progress_bar("filtering", unit="messages") as update:
            done = [0]

            def advance() -> None:
                done[0] += 1
                if done[0] % 50 == 0 or done[0] == total:
                    update(done[0], total)

            stats = rewrite_bag(source, staging, topic, replace, advance, observe)
    console.print(
        f"wrote {bag_out}: {stats.messages} messages, {stats.replaced} clouds filtered",
        highlight=False,
    )
    _print_report(chain)


@reports_errors
def score_filter(
    data: Annotated[
        Path,
        typer.Argument(
            help="A simulator bag (with labels.npz) or a KITTI sequence with SemanticKITTI labels/."
        ),
    ],
    names: FilterOption = None,
    config: FilterConfigOption = None,
    labels: Annotated[
        Path | None, typer.Option(help="labels.npz of `slam simulate` (default: beside the bag).")
    ] = None,
    scan_topic: ScanTopicOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Score a filter chain on labelled scans: per class the fraction kept and removed, and the
    time per scan of each filter.

    SemanticKITTI `.label` files (in `labels/` beside `velodyne/`) are read as ground (40, 44, 48,
    49, 60, 72), vegetation (70, 71) and other.

    [bold]Examples[/]

      slam score-filter sim/run.bag --filter ransac_ground
      slam score-filter sim/run.bag --config panel_pole --json
      slam score-filter kitti/sequences/08 --filter ransac_ground
    """
    chain = _chain(names, config)
    with open_source([data], mounted_input(InputConfig(scan_topic=scan_topic), [data])) as source:
        if isinstance(source, KittiSource):
            label_dir = source.path / "labels"
            files = sorted(label_dir.glob("*.label"))
            if not files:
                raise SlamError(f"{label_dir}: no SemanticKITTI .label files")
            class_names: tuple[str, ...] = ("other", "ground", "vegetation")

            def labels_of(k: int, scan: Scan) -> np.ndarray:
                return semantic_kitti_classes(np.fromfile(files[k], dtype=np.uint32))
        else:
            path = labels or Path(data).parent / "labels.npz"
            table, class_names, _ = simulator_labels(path)

            def labels_of(k: int, scan: Scan) -> np.ndarray:
                if k >= len(table):
                    raise SlamError(f"{path}: labels for {len(table)} scans, the bag has more")
                return table[k][scan.source_index]

        scan_topic = (
            source.resolve_topic("scan") if isinstance(source, BagSource) else "velodyne_points"
        )
        total = next(t.count for t in source.topics() if t.name == scan_topic)
        records = source.records(["scan", "imu"])  # the IMU, where there is one, levels filters
        scans = (r for r in attach_gravity(records, source.config) if isinstance(r, Scan))
        with progress_bar("scoring") as update:
            result = score(scans, labels_of, class_names, chain, lambda n: update(n, total))
    if as_json:
        typer.echo(json.dumps(result, indent=2))
        return
    table = Table("class", "points", "kept", "removed", header_style="bold")
    for name, s in result["classes"].items():
        table.add_row(name, str(s["points"]), f"{s['kept']:.1%}", f"{s['removed']:.1%}")
    console.print(table)
    _print_report(chain)
