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
from slam.io.tf_tree import FrameTransform
from slam.sim.config import GnssConfig, ImuConfig, LidarConfig, SimConfig
from slam.sim.gnss import QUALITIES, GnssEpoch, GnssReceiver
from slam.sim.imu import Imu
from slam.sim.layout_truth import write_layout_truth
from slam.sim.lidar import Lidar
from slam.sim.regions import write_rows_region
from slam.sim.scene import CLASS_NAMES, Scene
from slam.sim.sweeps import sweeps
from slam.sim.topdown import TopDownMap
from slam.sim.trajectory import Trajectory

EPOCH = 1_700_000_000.0  # bag clock at simulation time 0
REFERENCE_RATE = 200.0
BASE_FRAME = "base_link"  # the vehicle's frame on the ground under the LiDAR, for /tf_static
# an Ouster's os_lidar frame in its os_sensor frame: turned 180° about z, 36 mm up (the clouds
# are in os_sensor; the transform is there as the driver publishes it)
OUSTER_LIDAR = FrameTransform("os_sensor", "os_lidar", (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.03618))
RANGE_BINS = (0.0, 3.0, 6.0, 12.0, 25.0, np.inf)
MOVERS_FILE = "movers.csv"
MOVERS_RATE = 10.0


@dataclass
class LabelStats:
    """Returns per class and range bin (m), for `slam simulate --stats`."""

    counts: np.ndarray = field(
        default_factory=lambda: np.zeros((len(CLASS_NAMES), len(RANGE_BINS) - 1), np.int64)
    )

    def add(self, cls: np.ndarray, ranges: np.ndarray) -> None:
        hit = cls > 0
        bins = np.digitize(ranges[hit], RANGE_BINS[1:-1])
        per_class = self.counts.shape[1]
        flat = cls[hit].astype(np.intp) * per_class + bins
        self.counts += np.bincount(flat, minlength=self.counts.size).reshape(self.counts.shape)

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


@dataclass
class _Clock:
    """When each message falls: the whole sweeps, and the IMU and GNSS stamps within them."""

    period: float
    scans: int
    imu_times: np.ndarray
    gnss_times: np.ndarray

    @classmethod
    def of(cls, config: SimConfig, period: float, duration: float) -> _Clock:
        scans = int(np.floor(duration / period + 1e-9))
        return cls(
            period,
            scans,
            _sample_times(scans * period, config.imu.rate_hz),
            _sample_times(scans * period, config.gnss.rate_hz),
        )

    @property
    def duration(self) -> float:
        return self.scans * self.period

    def in_sweep(self, times: np.ndarray, k: int) -> np.ndarray:
        """The stamps of `times` that fall in sweep k."""
        return times[np.floor(times / self.period + 1e-6).astype(int) == k]


def _sample_times(duration: float, rate_hz: float) -> np.ndarray:
    return np.arange(int(np.floor(duration * rate_hz + 1e-6))) / rate_hz


@dataclass
class _Truth:
    """What the simulator knows behind the bag: every point's class, the sweep stamps, every GNSS
    epoch's truth, the label statistics and the top-down map."""

    labels: np.ndarray
    stamps: np.ndarray
    topdown: TopDownMap
    stats: LabelStats = field(default_factory=LabelStats)
    epochs: list[GnssEpoch] = field(default_factory=list)

    @classmethod
    def empty(cls, config: SimConfig, scene: Scene, scans: int) -> _Truth:
        margin = config.park.fence_margin + 2.0
        topdown = TopDownMap(
            (scene.x_min - margin, scene.x_max + margin),
            (scene.y_min - margin, scene.y_max + margin),
            config.lidar.columns,
        )
        labels = np.zeros((scans, config.lidar.beams * config.lidar.columns), np.uint8)
        return cls(labels, np.zeros(scans), topdown)

    def add_sweep(
        self, k: int, points: np.ndarray, cls: np.ndarray, trajectory: Trajectory, clock: _Clock
    ) -> None:
        start = k * clock.period
        self.labels[k] = cls
        self.stamps[k] = EPOCH + start
        self.stats.add(cls, points["range"] * 1e-3)
        self.topdown.add_sweep(points, trajectory, start, clock.period)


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
    imu, receiver = _imu_and_receiver(config, scene)
    clock = _Clock.of(config, lidar.period, trajectory.duration)
    truth = _Truth.empty(config, scene, clock.scans)
    bag = out_dir / bag_name(config)
    with BagWriter(bag, config.format) as writer:
        if config.tf_static:
            writer.write_tf_static(EPOCH + min(0.0, config.imu.time_offset), mounting(config))
        queue = _Queue(writer)
        for k, (points, cls) in enumerate(
            sweeps(config, scene, trajectory, lidar, clock.scans, workers)
        ):
            _queue_imu(queue, config.imu, imu, trajectory, clock.in_sweep(clock.imu_times, k))
            truth.epochs += _queue_gnss(
                queue, config.gnss, receiver, trajectory, clock.in_sweep(clock.gnss_times, k)
            )
            truth.add_sweep(k, points, cls, trajectory, clock)
            _queue_cloud(queue, config.lidar, points, EPOCH + k * clock.period, clock.period)
            queue.flush(EPOCH + k * clock.period)
            if progress is not None:
                progress(k + 1, clock.scans)
        queue.flush()
    return _write_truth(out_dir, bag, config, scene, trajectory, clock, truth)


def mounting(config: SimConfig) -> list[FrameTransform]:
    """The sensors' frames as their drivers publish them: the IMU in the LiDAR frame, the LiDAR
    and the GNSS antenna on the vehicle's base frame (the ground under the LiDAR)."""
    lidar, imu, gnss = config.lidar, config.imu, config.gnss
    mast = np.asarray(gnss.lever_arm) + (0.0, 0.0, lidar.mount_height)
    up = (0.0, 0.0, 0.0, 1.0)
    transforms = [
        FrameTransform(BASE_FRAME, lidar.frame_id, up, (0.0, 0.0, lidar.mount_height)),
        FrameTransform(lidar.frame_id, imu.frame_id, _xyzw(imu.mounting().as_quat()), imu.offset),
        FrameTransform(
            BASE_FRAME, gnss.frame_id, up, (float(mast[0]), float(mast[1]), float(mast[2]))
        ),
    ]
    return transforms + ([OUSTER_LIDAR] if lidar.frame_id == OUSTER_LIDAR.parent else [])


def _xyzw(q: np.ndarray) -> tuple[float, float, float, float]:
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def _imu_and_receiver(config: SimConfig, scene: Scene) -> tuple[Imu, GnssReceiver]:
    """The IMU and the GNSS receiver, each with its own noise stream from the seed."""
    seeds = np.random.SeedSequence(config.seed).spawn(3)
    imu_rng, gnss_rng = (np.random.default_rng(s) for s in seeds[1:])
    return Imu(config.imu, imu_rng), GnssReceiver(config.gnss, scene, gnss_rng)


def _queue_imu(
    queue: _Queue, config: ImuConfig, imu: Imu, trajectory: Trajectory, times: np.ndarray
) -> None:
    """The IMU samples taken at `times`, stamped `time_offset` late and recorded 1 ms after
    their stamp."""
    for sample in imu.samples(trajectory, times):
        sample.stamp += EPOCH + config.time_offset
        queue.push(sample.stamp + 0.001, lambda s=sample: queue.writer.write_imu(config.topic, s))


def _queue_gnss(
    queue: _Queue,
    config: GnssConfig,
    receiver: GnssReceiver,
    trajectory: Trajectory,
    times: np.ndarray,
) -> list[GnssEpoch]:
    """The fixes of the antenna (at the lever arm) at `times`, recorded 50 ms after their stamp."""
    lever = np.asarray(config.lever_arm, dtype=np.float64)
    epochs = []
    for t in times:
        antenna = trajectory.position(t) + trajectory.rotation(t).apply(lever)
        epoch = receiver.epoch(float(t), antenna)
        epoch.fix.stamp += EPOCH
        epochs.append(epoch)
        queue.push(
            epoch.fix.stamp + 0.05, lambda f=epoch.fix: queue.writer.write_gnss(config.topic, f)
        )
    return epochs


def _queue_cloud(
    queue: _Queue, config: LidarConfig, points: np.ndarray, stamp: float, period: float
) -> None:
    """The sweep stamped at its start, recorded when it ends plus the driver's latency."""
    record_time = stamp + period + config.latency
    queue.push(
        record_time,
        lambda: queue.writer.write_cloud(
            config.topic, stamp, config.frame_id, points, record_time=record_time
        ),
    )


def _write_truth(
    out_dir: Path,
    bag: Path,
    config: SimConfig,
    scene: Scene,
    trajectory: Trajectory,
    clock: _Clock,
    truth: _Truth,
) -> SimulationResult:
    """The files beside the bag: reference, labels, GNSS truth, top-down map, meta.json, rows,
    the layout and terrain truth."""
    _write_reference(out_dir / "reference_tum.txt", trajectory, clock.duration)
    _write_labels(out_dir / "labels.npz", truth, config.lidar)
    _write_gnss_truth(out_dir / "gnss_truth.csv", truth.epochs)
    truth.topdown.render(out_dir / "topdown.png", trajectory, clock.duration)
    if scene.movers:
        _write_movers(out_dir / MOVERS_FILE, scene, clock.duration)
    quality_counts = {
        q: sum(1 for e in truth.epochs if QUALITIES[e.quality] == q) for q in QUALITIES
    }
    result = SimulationResult(
        out_dir,
        bag,
        clock.scans,
        clock.imu_times.size,
        len(truth.epochs),
        clock.duration,
        truth.stats,
        quality_counts,
    )
    _write_meta(out_dir / "meta.json", config, scene, trajectory, result)
    write_rows_region(out_dir / "meta.json", out_dir / "rows.geojson")
    write_layout_truth(out_dir, scene)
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


def _write_labels(path: Path, truth: _Truth, lidar: LidarConfig) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(
                f,
                labels=truth.labels,
                stamps=truth.stamps,
                class_names=np.array(CLASS_NAMES),
                beams=lidar.beams,
                columns=lidar.columns,
            )


def _write_movers(path: Path, scene: Scene, duration: float) -> None:
    """Where each mover stands (on the smooth ground) at 10 Hz on the bag clock: what a map's
    dynamic leftovers can be checked against."""
    t = np.arange(0.0, duration + 1e-9, 1.0 / MOVERS_RATE)
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["stamp", "mover", "kind", "x", "y", "z", "heading"])
        for i, mover in enumerate(scene.movers):
            xy, heading = mover.pose(t)
            z = scene.height(xy, rough=False)
            for k in range(t.size):
                w.writerow(
                    [
                        f"{t[k] + EPOCH:.3f}",
                        i,
                        mover.kind,
                        f"{xy[k, 0]:.4f}",
                        f"{xy[k, 1]:.4f}",
                        f"{z[k]:.4f}",
                        f"{np.mod(heading[k] + np.pi, 2 * np.pi) - np.pi:.5f}",
                    ]
                )


def _write_gnss_truth(path: Path, epochs: list[GnssEpoch]) -> None:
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
        "imu_rotation": list(_xyzw(config.imu.mounting().as_quat())),
        "imu_time_offset": config.imu.time_offset,
        "tf_static": [
            {
                "parent": t.parent,
                "child": t.child,
                "rotation": t.rotation,
                "translation": t.translation,
            }
            for t in mounting(config)
        ]
        if config.tf_static
        else None,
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
        "movers": {
            "file": MOVERS_FILE if scene.movers else None,
            "rate_hz": MOVERS_RATE,
            "list": [m.as_dict() for m in scene.movers],
        },
        "path_length_m": trajectory.travelled(0.0, result.duration),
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
            # per row and table: its base line's height at the table's centre and its grade along
            # x; the panel's low edge runs low_edge_m above that line
            "table_base_z": [[float(z) for z in r.table_base] for r in scene.rows],
            "table_grade": [[float(g) for g in r.table_grade] for r in scene.rows],
            "low_edge_m": park.low_edge,
        },
        "gnss_quality": result.gnss_quality,
        "label_stats": result.stats.as_dict(),
        "config": config.model_dump(mode="json"),
    }
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(meta, indent=2))
