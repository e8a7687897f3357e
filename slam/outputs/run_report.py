"""run.json's content: what was read, what the graph did, GNSS use by reason, time per stage."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from slam.config import SlamConfig
from slam.gnss.dropout import GnssDropout
from slam.io.extrinsics import Extrinsics
from slam.mapper import MapperResult
from slam.odometry.degeneracy import degeneracy_summary
from slam.outputs.gnss_used import GNSS_USED
from slam.outputs.input_warnings import input_warnings


def run_report(
    paths: list[Path],
    fmt: str,
    config: SlamConfig,
    result: MapperResult,
    filters: list[dict[str, Any]],
    dropout: GnssDropout,
    wall: float,
    extrinsics: Extrinsics,
) -> dict[str, Any]:
    duration = float(result.stamps[-1] - result.stamps[0])
    gnss = result.gnss.summary() if result.gnss is not None else {"fixes": 0, "used": 0}
    gnss = {"by_reason": {}, **gnss}
    if result.gnss is not None:
        gnss["used_file"] = GNSS_USED
    return {
        "input": {"paths": [str(p.resolve()) for p in paths], "format": fmt},
        "frame": result.frame,
        "origin": result.origin,
        "counts": result.counts,
        "warnings": input_warnings(result.counts, gnss, config)
        + extrinsics.warnings
        + (result.setup.warnings() if result.setup is not None else [])
        + (result.lever.warnings() if result.lever is not None else []),
        "extrinsics": extrinsics.report(),
        "filters": filters,
        "gnss": {
            "enabled": config.gnss.enabled,
            "lever_arm": list(config.gnss.lever_arm or (0.0, 0.0, 0.0)),
            "dropout": dropout.specs,
            **gnss,
        },
        "graph": {
            "optimizer": config.graph.optimizer,
            "nodes": result.graph.nodes,
            "factors": len(result.graph.factors),
            "initial_error": result.solution.initial_error,
            "final_error": result.solution.final_error,
            "iterations": result.solution.iterations,
        },
        "submaps": len(result.submaps),
        "degeneracy": degeneracy_summary(
            result.degeneracy, config.odometry.advanced.degeneracy_threshold
        ),
        "loops": result.loops.summary() if result.loops is not None else None,
        "imu": result.imu.summary(result.solution) if result.imu is not None else None,
        "gravity": result.gravity.summary(result.solution) if result.gravity is not None else None,
        "setup_checks": _setup_checks(result),
        "seconds": {**result.seconds, "wall_before_outputs": wall},
        "seconds_per_scan_by_tenth": result.pace,
        "peak_memory_mb": {stage: round(mb, 1) for stage, mb in result.peak_mb.items()},
        "data_seconds": duration,
        "real_time_factor": wall / duration if duration > 0 else None,
        "scans_per_second": result.counts["nodes"] / wall if wall > 0 else None,
    }


def _setup_checks(result: MapperResult) -> dict[str, Any] | None:
    """The IMU's checks and the lever arm's, where there were any."""
    checks = result.setup.summary() if result.setup is not None else {}
    if result.lever is not None:
        checks["gnss_lever_arm"] = result.lever.summary()
    return checks or None
