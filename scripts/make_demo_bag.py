#!/usr/bin/env python3
"""A small Ouster-style bag (64×1024 clouds at 10 Hz, IMU at 100 Hz, RTK fixes at 5 Hz) for the demo."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from scripts.bench_io import ouster_cloud  # noqa: E402
from slam.io.bag_writer import BagWriter  # noqa: E402
from slam.io.records import COVARIANCE_TYPE_DIAGONAL_KNOWN, STATUS_GBAS_FIX, GnssFix, ImuSample  # noqa: E402


def main(out: Path, seconds: float = 3.0) -> None:
    rng = np.random.default_rng(7)
    t0 = 1_700_000_000.0
    with BagWriter(out, "ros1") as writer:
        for k in range(int(seconds * 100)):
            t = t0 + 0.01 * k
            if k % 10 == 0:
                writer.write_cloud("/ouster/points", t, "os_sensor", ouster_cloud(rng), record_time=t + 0.1)
            writer.write_imu("/ouster/imu", ImuSample(t, rng.normal(0, 0.01, 3), np.array([0, 0, 9.81]), frame_id="os_imu"))
            if k % 20 == 0:
                writer.write_gnss("/fix", GnssFix(t, 48.0 + 1e-7 * k, 11.0, 500.0, STATUS_GBAS_FIX,
                                                  covariance=np.diag([4e-4, 4e-4, 1e-3]),
                                                  covariance_type=COVARIANCE_TYPE_DIAGONAL_KNOWN, frame_id="gnss"))
    print(f"wrote {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "demo_out/demo.bag"))
