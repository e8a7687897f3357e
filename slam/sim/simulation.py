"""Run the simulator: a bag any ROS tool can open, and the truth behind every message."""

from __future__ import annotations

import csv
import heapq
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from slam.io.atomic import atomic_path
from slam.io.bag_writer import BagWriter
from slam.sim.config import SimConfig
from slam.sim.gnss import QUALITIES, GnssReceiver
from slam.sim.imu import Imu
from slam.sim.lidar import Lidar
from slam.sim.regions import write_rows_region
from slam.sim.scene import CLASS_NAMES, Scene
from slam.sim.sweeps import sweeps
from slam.sim.topdown import TopDownMap
from slam.sim.trajectory import Trajectory

EPOCH = 1_700_000_000.0  # bag clock at simulation time 0
REFERENCE_RATE = 200.0
RANGE_BINS = (0.0, 3.0, 6.0, 12.0, 25.0, np.inf)


@dataclass
class LabelStats:
    """Returns per class and range bin (m), for `slam simulate --stats`."""

    counts: np.ndarray = field(
        default_factory=lambda: np.zeros((len(CLASS_NAMES), len(RANGE_BINS) - 1), np.int64)
    )

    def add(self, cls: np.ndarray, ranges: np.ndarray) -> None:
        hit = cls > 0
        bins = np.digitize(ranges[hit], RANGE_BINS[1:-1])
        np.add.at(self.counts, (cls[hit], bins), 1)

    def as_dict(self) -> dict[str, Any]:
        labels = [f"{RANGE_BINS[i]:g}-{RANGE_BINS[i + 1]:g} m" for i in range(len(RANGE_BINS) - 1)]
        per_bin = self.counts.sum(axis=0)
        total = self.counts.sum()
        return {
            "range_bins": labels,
            "returns": int(total),
            "fraction": {
                CLASS_NAMES[c]: float(self.counts[c].sum() / max(total, 1))
                for c in range(1, len(CLASS_NAMES))
            },
            "fraction_by_range": {
                CLASS_NAMES[c]: [float(v) for v in self.counts[c] / np.maximum(per_bin, 1)]
                for c in range(1, len(CLASS_NAMES))
            },
            "returns_by_range": [int(v) for v in per_bin],
        }


@dataclass
class SimulationResult:
    out_dir: Path
    bag: Path
    scans: int
    imu: int
    gnss: int
    duration: float
    stats: LabelStats
    gnss_quality: dict[str, int]


def bag_name(config: SimConfig) -> str:
    return "run.bag" if config.format == "ros1" else "run"


class _Queue:
    """Messages in record-time order (the order a recorder writes them)."""

    def __init__(self, writer: BagWriter) -> None:
        self.writer = writer
        self.heap: list[tuple[float, int, Callable[[], None]]] = []
        self.n = 0

    def push(self, record_time: float, write: Callable[[], None]) -> None:
        heapq.heappush(self.heap, (record_time, self.n, write))
        self.n += 1

    def flush(self, until: float = np.inf) -> None:
        while self.heap and self.heap[0][0] <= until:
            heapq.heappop(self.heap)[2]()


def simulate(
    config: SimConfig,
    out_dir: Path,
    progress: Callable[[int, int], None] | None = None,
    workers: int = 1,
) -> SimulationResult:
    """Simulate the drive and write the bag, reference, labels, GNSS truth and meta.json.

    LiDAR sweeps run on `workers` processes; the outputs do not depend on how many.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = Scene(config)
    trajectory = Trajectory(config, scene)
    lidar = Lidar(config.lidar)
    seeds = np.random.SeedSequence(config.seed).spawn(3)
    imu_rng, gnss_rng = (np.random.default_rng(s) for s in seeds[1:])
    imu = Imu(config.imu, imu_rng)
    receiver = GnssReceiver(config.gnss, scene, gnss_rng)
    lever = np.asarray(config.gnss.lever_arm, dtype=np.float64)

    period = lidar.period
    duration = trajectory.duration
    n_scans = int(np.floor(duration / period + 1e-9))
    imu_times = (
        np.arange(int(np.floor(n_scans * period * config.imu.rate_hz + 1e-6))) / config.imu.rate_hz
    )
    gnss_times = (
        np.arange(int(np.floor(n_scans * period * config.gnss.rate_hz + 1e-6)))
        / config.gnss.rate_hz
    )
    imu_scan = np.floor(imu_times / period + 1e-6).astype(int)  # the sweep each sample falls in
    gnss_scan = np.floor(gnss_times / period + 1e-6).astype(int)
    stats = LabelStats()
    margin = config.park.fence_margin + 2.0
    topdown = TopDownMap(
        (scene.x_min - margin, scene.x_max + margin), (scene.y_min - margin, scene.y_max + margin)
    )
    labels = np.zeros((n_scans, config.lidar.beams * config.lidar.columns), np.uint8)
    stamps = np.zeros(n_scans)
    epochs = []
    lc, ic, gc = config.lidar, config.imu, config.gnss

    bag = out_dir / bag_name(config)
    with BagWriter(bag, config.format) as writer:
        queue = _Queue(writer)
        for k, (points, cls) in enumerate(
            sweeps(config, scene, trajectory, lidar, n_scans, workers)
        ):
            start = k * period
            for sample in imu.samples(trajectory, imu_times[imu_scan == k]):
                sample.stamp += EPOCH
                queue.push(sample.stamp + 0.001, lambda s=sample: writer.write_imu(ic.topic, s))
            for t in gnss_times[gnss_scan == k]:
                antenna = trajectory.position(t) + trajectory.rotation(t).apply(lever)
                epoch = receiver.epoch(float(t), antenna)
                epoch.fix.stamp += EPOCH
                epochs.append(epoch)
                queue.push(
                    epoch.fix.stamp + 0.05, lambda f=epoch.fix: writer.write_gnss(gc.topic, f)
                )
            labels[k] = cls
            stamps[k] = EPOCH + start
            stats.add(cls, points["range"] * 1e-3)
            topdown.add_sweep(points, trajectory, start, period)
            queue.push(
                EPOCH + start + period + lc.latency,
                lambda p=points, s=EPOCH + start: writer.write_cloud(
                    lc.topic, s, lc.frame_id, p, record_time=s + period + lc.latency
                ),
            )
            queue.flush(EPOCH + start)
            if progress is not None:
                progress(k + 1, n_scans)
        queue.flush()

    _write_reference(out_dir / "reference_tum.txt", trajectory, n_scans * period)
    with atomic_path(out_dir / "labels.npz") as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(
                f,
                labels=labels,
                stamps=stamps,
                class_names=np.array(CLASS_NAMES),
                beams=lc.beams,
                columns=lc.columns,
            )
    _write_gnss_truth(out_dir / "gnss_truth.csv", epochs)
    topdown.render(out_dir / "topdown.png", trajectory, n_scans * period)
    quality_counts = {q: sum(1 for e in epochs if QUALITIES[e.quality] == q) for q in QUALITIES}
    result = SimulationResult(
        out_dir, bag, n_scans, imu_times.size, len(epochs), n_scans * period, stats, quality_counts
    )
    _write_meta(out_dir / "meta.json", config, scene, trajectory, result)
    write_rows_region(out_dir / "meta.json", out_dir / "rows.geojson")
    return result


def _write_reference(path: Path, trajectory: Trajectory, duration: float) -> None:
    t = np.arange(0.0, duration + 1e-9, 1.0 / REFERENCE_RATE)
    pos = trajectory.position(t)
    quat = trajectory.rotation(t).as_quat()  # x, y, z, w
    with atomic_path(path) as tmp:
        np.savetxt(
            tmp,
            np.c_[t + EPOCH, pos, quat],
            fmt=["%.9f"] + ["%.6f"] * 3 + ["%.9f"] * 4,
            header="timestamp tx ty tz qx qy qz qw (LiDAR pose in the local ENU frame)",
        )


def _write_gnss_truth(path: Path, epochs: list) -> None:
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(
            [
                "stamp",
                "lat",
                "lon",
                "alt",
                "east",
                "north",
                "up",
                "quality",
                "status",
                "sigma_h",
                "obstruction_deg",
            ]
        )
        for e in epochs:
            w.writerow(
                [
                    f"{e.fix.stamp:.9f}",
                    f"{e.truth_lla[0]:.10f}",
                    f"{e.truth_lla[1]:.10f}",
                    f"{e.truth_lla[2]:.4f}",
                    *(f"{v:.4f}" for v in e.truth_enu),
                    QUALITIES[e.quality],
                    e.fix.status,
                    f"{e.sigma_h:.4f}",
                    f"{e.obstruction_deg:.2f}",
                ]
            )


def _write_meta(
    path: Path, config: SimConfig, scene: Scene, trajectory: Trajectory, result: SimulationResult
) -> None:
    park = config.park
    meta = {
        "generator": "solarslam simulator",
        "seed": config.seed,
        "bag": result.bag.name,
        "format": config.format,
        "epoch": EPOCH,
        "duration_s": result.duration,
        "counts": {"scans": result.scans, "imu": result.imu, "gnss": result.gnss},
        "topics": {
            "points": config.lidar.topic,
            "imu": config.imu.topic,
            "gnss": config.gnss.topic,
        },
        "frames": {
            "lidar": config.lidar.frame_id,
            "imu": config.imu.frame_id,
            "gnss": config.gnss.frame_id,
        },
        "origin": {
            "lat": config.gnss.origin[0],
            "lon": config.gnss.origin[1],
            "alt": config.gnss.origin[2],
        },
        "world_frame": "local ENU at origin: x east (along the rows), y north, z up",
        "lever_arm": list(config.gnss.lever_arm),
        "imu_offset": list(config.imu.offset),
        "reference": {
            "file": "reference_tum.txt",
            "rate_hz": REFERENCE_RATE,
            "frame": "LiDAR in world",
        },
        "labels": {
            "file": "labels.npz",
            "class_names": list(CLASS_NAMES),
            "layout": "labels[k] holds scan k's points in cloud order (beam-major, beams × columns)",
        },
        "path_length_m": float(trajectory.distance(result.duration) - trajectory.distance(0.0)),
        "layout": {
            "rows_y": [r.y for r in scene.rows],
            "row_spacing": park.row_spacing,
            "tables_x": [
                [float(a), float(b)]
                for a, b in zip(scene.rows[0].table_x0, scene.rows[0].table_x1, strict=True)
            ],
            "panel_edges_y": [[r.y_low, r.y_high] for r in scene.rows],
            "pole_lines_y": [list(r.pole_lines) for r in scene.rows],
            "tilt_deg": park.tilt_deg,
        },
        "gnss_quality": result.gnss_quality,
        "label_stats": result.stats.as_dict(),
        "config": config.model_dump(mode="json"),
    }
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(meta, indent=2))
