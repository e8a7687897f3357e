"""Checks that catch a wrong sensor set-up before the user trusts the map: the configured IMU
rotation against the gyro's rates and against the ground under the first scan, and the IMU's
time offset. They only report (run.json, one console line per finding); the map is made with
the configuration as given.

The gyro decides the rotation where the drive turned about two axes (turns and the roll and
pitch of rough ground): a turn about the vertical keeps gravity where it is, so a mounting
turned 180 degrees about z shows only in the roll and pitch rates. With turns about the vertical
alone, the gyro checks where the configured rotation puts that axis, and gravity against the
ground checks the tilt. The accelerometer against the registered motion sees the rest: a
mounting turned about the vertical turns the stops, starts and the slope's pull with it. It
holds where the gyro cannot: a wrong rotation misleads the registered roll and pitch (the gyro's
prediction and deskew), not the translation the scan geometry holds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from slam.geometry.axis_rotations import (
    AXIS_ALIGNED,
    angle_between,
    describe_turn,
    format_quaternion,
    nearest_axis_aligned,
    quaternion_list,
)
from slam.imu.accel_fit import AccelFit, fit_accel_rotation, velocity_changes
from slam.imu.ground_gravity import ground_normal, tilt_degrees
from slam.imu.gyro_attitude import GyroAttitude
from slam.imu.gyro_fit import GyroFit, fit_gyro_rotation, misfit, rate_pairs
from slam.imu.time_offset import TimeOffset, estimate_time_offset

MISFIT_DEGREES = 5.0  # a configured rotation this far from the fitted one is wrong ...
MISFIT_RATIO = 1.5  # ... when its rates' misfit is this many times the fitted one's
SNAP_DEGREES = 10.0  # a fitted rotation this close to an axis-aligned one is taken to be it
MIN_EXCITATION = 0.005  # rad/s RMS about an axis: below it, the drive did not turn about it
EXCITATION_NOISE = 3.0  # ... nor below this many times the fit's misfit per axis
GRAVITY_DEGREES = 10.0  # beyond any slope a vehicle drives on
REPORTED_OFFSET = 0.005  # s: a time offset this large is worth setting
ACCEL_RATIO = 2.0  # the accelerometer's best mounting explains the motion this many times
# better than the configured one (and than the next best, or the drive did not tell them apart)
ACCEL_TRUSTED = 0.5  # m/s per pair of spans: a mounting the accelerometer explains worse than
# this was judged on a registration that a wrong rotation has broken (right ones: ~0.06)


@dataclass
class RotationCheck:
    """The gyro's verdict on input.imu_rotation."""

    verdict: str  # "fits", "does not fit", "not enough excitation", "too short"
    fit: GyroFit | None = None
    fitting: Rotation | None = None  # the rotation the data says (axis-aligned where close)

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {"verdict": self.verdict}
        if self.fit is not None:
            out |= {
                "fitted": quaternion_list(self.fit.rotation),
                "residual": self.fit.residual,
                "configured_residual": self.fit.configured_residual,
                "excitation": self.fit.excitation.tolist(),
                "windows": self.fit.windows,
            }
        if self.fitting is not None:
            out["fitting"] = quaternion_list(self.fitting)
        return out


@dataclass
class AccelCheck:
    """The accelerometer's verdict on input.imu_rotation."""

    verdict: str  # "fits", "does not fit", "not enough excitation", "too short"
    fit: AccelFit | None = None

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {"verdict": self.verdict}
        if self.fit is not None:
            out |= {
                "fitting": quaternion_list(self.fit.rotation),
                "residual": self.fit.residual,
                "configured_residual": self.fit.configured_residual,
                "runner_up_residual": self.fit.runner_up_residual,
                "windows": self.fit.windows,
            }
        return out


@dataclass
class GravityCheck:
    """The IMU's gravity against the ground under the first scan."""

    verdict: str  # "fits", "does not fit", "no gravity", "no ground"
    tilt: float | None = None  # degrees between the IMU's up and the ground's normal
    cells: int = 0  # ground cells the plane rests on
    fitting: Rotation | None = None  # the smallest change of the rotation that levels them
    accel_misfit: float | None = None  # m/s: the best level mounting's, where one was ranked
    turn_known: bool = True  # False: the turn about the vertical is left to a run with `fitting`

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {"verdict": self.verdict, "tilt_degrees": self.tilt}
        out["ground_cells"] = self.cells
        if self.fitting is not None:
            out["fitting"] = quaternion_list(self.fitting)
            out["accel_misfit"] = self.accel_misfit
            out["turn_about_vertical_known"] = self.turn_known
        return out


def _snapped(rotation: Rotation) -> Rotation:
    nearest, degrees = nearest_axis_aligned(rotation)
    return nearest if degrees <= SNAP_DEGREES else rotation


def _aligned(configured: Rotation, source: np.ndarray, target: np.ndarray) -> Rotation:
    """The configured rotation turned by the least that takes its image of `source` (IMU
    frame) onto `target` (LiDAR frame)."""
    mapped = configured.apply(source)
    turn, _ = Rotation.align_vectors(target[None, :], mapped[None, :])
    return turn * configured


def check_rotation(
    stamps: np.ndarray,
    rotations: Rotation,
    attitude: GyroAttitude,
    configured: Rotation,
    offset: float = 0.0,
) -> RotationCheck:
    """The gyro's verdict, from spans whose IMU stamps are moved by `offset`."""
    pairs = rate_pairs(stamps, rotations, attitude, offset)
    fit = fit_gyro_rotation(pairs, configured)
    if fit is None:
        return RotationCheck("too short")
    if fit.excitation[0] < MIN_EXCITATION:
        return RotationCheck("not enough excitation", fit)
    noise = fit.residual / np.sqrt(3.0)
    two_axes = fit.excitation[1] >= max(MIN_EXCITATION, EXCITATION_NOISE * noise)
    if two_axes:
        fitting = _snapped(fit.rotation)
    else:  # only the main axis is known: move the configured rotation the least to fit it
        main = fit.axes[:, 0]
        fitting = _snapped(_aligned(configured, fit.rotation.inv().apply(main), main))
    wrong = angle_between(
        configured, fitting
    ) > MISFIT_DEGREES and fit.configured_residual > MISFIT_RATIO * misfit(pairs, fitting)
    if wrong:
        return RotationCheck("does not fit", fit, fitting)
    return RotationCheck("fits" if two_axes else "not enough excitation", fit, fitting)


def check_accel(
    stamps: np.ndarray,
    poses: np.ndarray,
    imu_stamps: np.ndarray,
    accel: np.ndarray,
    configured: Rotation,
    down: np.ndarray | None = None,
) -> AccelCheck:
    """The accelerometer's verdict from the registered poses (N, 4, 4) at `stamps`; `down`:
    gravity's direction in their frame, as the configured rotation levelled it."""
    changes = velocity_changes(stamps, poses, imu_stamps, accel)
    fit = fit_accel_rotation(changes, configured, down)
    if fit is None:
        return AccelCheck("too short")
    if fit.runner_up_residual < ACCEL_RATIO * fit.residual:
        return AccelCheck("not enough excitation", fit)
    wrong = (
        angle_between(configured, fit.rotation) > MISFIT_DEGREES
        and fit.configured_residual > ACCEL_RATIO * fit.residual
    )
    return AccelCheck("does not fit" if wrong else "fits", fit)


def check_gravity(
    gravity: np.ndarray | None,
    points: np.ndarray | None,
    configured: Rotation,
    accel: AccelFit | None = None,
) -> GravityCheck:
    """`gravity`: the unit gravity of the first scan as the configured rotation gives it. The
    rotation that fits is the axis-aligned mounting that levels the ground and that the
    accelerometer's fit likes best (gravity alone leaves the turn about the vertical open), else
    the level one nearest the smallest change of the configured one that levels it: also where
    the accelerometer explains no level mounting within ACCEL_TRUSTED, since the wrong rotation
    then broke the registration it is judged on."""
    if gravity is None:
        return GravityCheck("no gravity")
    normal, cells = ground_normal(points) if points is not None else (None, 0)
    if normal is None:
        return GravityCheck("no ground", cells=cells)
    tilt = tilt_degrees(gravity, normal)
    up_in_imu = configured.inv().apply(-gravity)
    smallest = _aligned(configured, up_in_imu, normal)
    ups = AXIS_ALIGNED.apply(up_in_imu)
    level = np.flatnonzero(
        np.degrees(np.arccos(np.clip(ups @ normal, -1.0, 1.0))) <= GRAVITY_DEGREES
    )
    fitting, misfit, known = _snapped(smallest), None, False
    if level.size:
        if accel is not None:
            best = int(level[np.argmin(accel.residuals[level])])
            misfit = float(accel.residuals[best])
            known = misfit <= ACCEL_TRUSTED
        if not known:  # the level mounting nearest the smallest change
            best = int(level[np.argmin([angle_between(AXIS_ALIGNED[k], smallest) for k in level])])
        fitting = AXIS_ALIGNED[best]
    verdict = "does not fit" if tilt > GRAVITY_DEGREES else "fits"
    return GravityCheck(verdict, tilt, cells, fitting, misfit, known)


@dataclass
class SetupCheck:
    """Every check's result, for run.json and the console."""

    configured: Rotation
    rotation: RotationCheck
    accel: AccelCheck
    gravity: GravityCheck
    time_offset: TimeOffset
    configured_offset: float

    def summary(self) -> dict[str, Any]:
        return {
            "imu_rotation": {
                "configured": quaternion_list(self.configured),
                "gyro": self.rotation.summary(),
                "accel": self.accel.summary(),
                "gravity": self.gravity.summary(),
            },
            "imu_time_offset": {
                "configured": self.configured_offset,
                "estimated": self.time_offset.estimate,
                "correlation": self.time_offset.correlation,
                "halves": list(self.time_offset.halves),
                "consistent": self.time_offset.consistent,
            },
        }

    def warnings(self) -> list[str]:
        """One line for a rotation that does not fit (the gyro's word where it has one, then
        gravity's, then the accelerometer's), else one for a time offset worth setting (a wrong
        rotation misleads the registration, and the offset with it)."""
        lines = []
        key = f"input.imu_rotation {format_quaternion(self.configured)} does not fit"
        fitting = None
        if self.rotation.verdict == "does not fit":
            fitting = self.rotation.fitting
            lines.append(f"{key}: the gyro fits {self._suggestion(fitting)}")
        elif self.gravity.verdict == "does not fit" and self.rotation.verdict != "fits":
            fitting = self.gravity.fitting
            line = (
                f"{key}: its gravity is {self.gravity.tilt:.0f}° off the ground under the first "
                f"scan, which fits {self._suggestion(fitting)}"
            )
            if not self.gravity.turn_known:
                line += (
                    ", then run again: the turn about the vertical is not known yet (gravity "
                    "does not see it, and the accelerometer is judged on a registration this "
                    "rotation broke)"
                )
            lines.append(line)
        elif self.accel.verdict == "does not fit" and self.rotation.verdict != "fits":
            fitting = self.accel.fit.rotation
            lines.append(
                f"{key}: the accelerometer against the registered motion fits "
                f"{self._suggestion(fitting)}"
            )
        estimate = self.time_offset.estimate
        if (
            fitting is None
            and self.time_offset.consistent
            and abs(estimate - self.configured_offset) > REPORTED_OFFSET
        ):
            left = estimate - self.configured_offset
            lines.append(
                "the IMU's clock and the LiDAR's disagree: the gyro fits the registered rotations "
                f"best with the IMU's stamps moved by {1e3 * left:+.1f} ms "
                f"(input.advanced.imu_time_offset: {estimate:.4f}); the registration follows the "
                "IMU's clock, so the true offset can be larger or of the other sign: check the "
                "drivers' time synchronisation"
            )
        return lines

    def _suggestion(self, fitting: Rotation) -> str:
        q = format_quaternion(fitting)
        turn = describe_turn(fitting * self.configured.inv())
        return f"{q} ({turn}); set input.imu_rotation: {q}"


def check_setup(
    stamps: np.ndarray,
    poses: np.ndarray,
    imu_stamps: np.ndarray,
    gyro: np.ndarray,
    accel: np.ndarray,
    gravity: np.ndarray | None,
    first_points: np.ndarray | None,
    configured: Rotation,
    configured_offset: float = 0.0,
    down: np.ndarray | None = None,
) -> SetupCheck:
    """All checks on the registered poses (N, 4, 4) at `stamps`; `imu_stamps` already carry
    `configured_offset`; `down` is gravity's direction in the poses' frame. The rotation is
    fitted once, the time offset estimated with it, and the rotation fitted again at that
    offset."""
    rotations = Rotation.from_matrix(poses[:, :3, :3])
    attitude = GyroAttitude(imu_stamps, gyro)
    first = check_rotation(stamps, rotations, attitude, configured)
    turn = first.fit.rotation if first.fit is not None else configured
    offset = estimate_time_offset(stamps, rotations, attitude, turn, configured_offset)
    rotation = first
    if offset.estimate is not None:
        residual = offset.estimate - configured_offset
        rotation = check_rotation(stamps, rotations, attitude, configured, residual)
    accel_check = check_accel(stamps, poses, imu_stamps, accel, configured, down)
    gravity_check = check_gravity(gravity, first_points, configured, accel_check.fit)
    return SetupCheck(configured, rotation, accel_check, gravity_check, offset, configured_offset)
