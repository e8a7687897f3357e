"""What a run went on without, one line each: printed on stderr by `slam run` and kept in
run.json, so that nothing in the input is dropped silently (a driver's repeated stamps can
cost most of a recording's scans)."""

from __future__ import annotations

from typing import Any

from slam.config import SlamConfig
from slam.io.imu_screen import imu_unusable
from slam.io.scan_gaps import GAP_SWEEPS
from slam.odometry.scan_usability import out_of_range_reason


def input_warnings(counts: dict[str, int], gnss: dict[str, Any], config: SlamConfig) -> list[str]:
    """One line per kind of input the run dropped or could not use, with its count (`gnss`: the
    fixes' summary, by reason)."""
    scans = counts["scans"]
    lines = []
    if gnss["fixes"] and not gnss["used"]:
        why = ", ".join(f"{reason} {n}" for reason, n in gnss["by_reason"].items())
        lines.append(
            f"none of the {gnss['fixes']} GNSS fixes used ({why}): the map is not georeferenced"
        )
    if counts.get("out_of_order_scans"):
        hint = (
            "; input.stamp_source: record stamps them with the bag's record time"
            if config.input.stamp_source == "header"
            else ""
        )
        lines.append(
            f"{counts['out_of_order_scans']} of {scans} scans dropped: stamped at or before "
            f"the scan before them ({config.input.stamp_source} stamps going backwards or "
            f"repeated{hint})"
        )
    if counts.get("out_of_range_scans"):
        lines.append(
            f"{counts['out_of_range_scans']} of {scans} scans had "
            f"{out_of_range_reason(config.odometry)}: the motion was carried on over them"
        )
    if counts.get("bad_time_scans"):
        lines.append(
            f"{counts['bad_time_scans']} of {scans + counts['bad_time_scans']} scans skipped: "
            "their per-point times fit no "
            "unit, unlike the scans before them (input.time_field names the field and its scale)"
        )
    if counts.get("scan_gaps"):
        lines.append(
            f"{counts['scan_gaps']} gaps between scans longer than {GAP_SWEEPS:g} sweeps, the "
            f"longest {counts['longest_scan_gap_s']:.6g} s before scan {counts['longest_scan_gap_at']}: "
            "a paused recording or a wrong header stamp (input.stamp_source: record takes the "
            "bag's record time)"
        )
    if imu_unusable(counts):
        lines.append(
            f"IMU unusable: all {counts['imu_samples']} samples hold NaN or inf readings; "
            "mapped without it"
        )
    elif counts.get("imu_bad_samples"):
        lines.append(
            f"{counts['imu_bad_samples']} of {counts['imu_samples']} IMU samples skipped: "
            "NaN or inf readings"
        )
    return lines
