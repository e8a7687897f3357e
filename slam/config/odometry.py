"""Config section for scan-matching odometry (KISS-ICP) and the noise we assign to its steps."""

from __future__ import annotations

from typing import ClassVar

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

from slam.config.section import ADVANCED, Section


class OdometryAdvanced(BaseModel):
    """KISS-ICP, the Gaussian refinement, the predicted motion and the odometry factor's noise."""

    model_config = ConfigDict(extra="forbid")

    min_points: int = Field(
        default=100,
        ge=1,
        description="fewer points after the pre-filters, or within min_range .. max_range, and a "
        "scan is not registered (too few to match: its pose follows the motion)",
    )
    voxel_size: float | None = Field(
        default=2.0,
        gt=0,
        description="m: KISS-ICP map voxel (coarse: the Gaussian refinement is the precise stage); "
        "null = max_range / 100",
    )
    max_points_per_voxel: int = Field(default=20, ge=1)
    initial_threshold: float = Field(
        default=0.5, gt=0, description="m: correspondence threshold before motion is known"
    )
    min_motion: float = Field(
        default=0.01,
        ge=0,
        description="m per scan below which the threshold is not adapted (a mower is slow)",
    )
    threads: int = Field(default=0, ge=0, description="registration threads; 0 = all cores")
    refine: bool = Field(
        default=True, description="refine each KISS-ICP pose against a map of voxel Gaussians"
    )
    refine_voxel: float = Field(default=0.5, gt=0, description="m: Gaussian map voxel")
    refine_sample: float = Field(
        default=0.25, gt=0, description="m: spacing of the scan points used to refine"
    )
    refine_points: int = Field(
        default=8000, ge=100, description="most scan points used to refine (4x that to map)"
    )
    refine_map_sample: float = Field(
        default=0.15, gt=0, description="m: spacing of the scan points added to the map"
    )
    refine_kernel: float = Field(
        default=3.0, gt=0, description="Cauchy kernel width, in voxel standard deviations"
    )
    refine_iterations: int = Field(default=12, ge=1, description="Gauss-Newton steps per scan")
    motion_prior_translation: float | None = Field(
        default=0.005,
        gt=0,
        description="m: the refinement is held to the predicted pose with this sigma per step "
        "(a mower's speed changes by millimetres in 0.1 s), so a direction the scan does not "
        "constrain (an open field with the ground filtered out) keeps the motion instead of "
        "sliding by decimetres; null = no prior",
    )
    motion_prior_rotation: float = Field(
        default=0.0025, gt=0, description="rad: idem, for the rotation"
    )
    motion_prior_lateral: float | None = Field(
        default=0.0005,
        gt=0,
        description="m: idem, sideways and up, where the vehicle is held to its wheels "
        "(nonholonomic); never looser than motion_prior_translation; null = that. Swaying "
        "vegetation pulls a scan sideways by millimetres a step while a mower's wheels do not "
        "slip",
    )
    jump_sigmas: float = Field(
        default=40.0,
        gt=0,
        description="motion-prior sigmas KISS-ICP's step may leave the prediction by before the "
        "prediction replaces it (0.2 m and 0.1 rad by default: a mower's speed changes by a "
        "centimetre a scan, its turn rate by milliradians)",
    )
    refine_radius: float = Field(
        default=60.0, gt=0, description="m: Gaussian map voxels kept around the sensor"
    )
    # The odometry factor's noise is a random walk calibrated on drift, not on one step's jitter:
    # scan-to-map errors hardly accumulate (simulated 130 m row: 1.4e-3 rad and 13 mm per axis
    # after 100 steps, i.e. 1.4e-4 rad and 1.3 mm per step as a random walk, while one step
    # jitters by 7e-4 rad). A looser model lets the graph bend the path to fit noisy fixes.
    sigma_translation: float = Field(
        default=0.002, gt=0, description="m: odometry step noise floor, per axis"
    )
    sigma_translation_per_m: float = Field(
        default=0.005, ge=0, description="added translation noise per metre of the step"
    )
    sigma_rotation: float = Field(
        default=0.00015, gt=0, description="rad: odometry step rotation noise floor, per axis"
    )
    sigma_rotation_per_rad: float = Field(
        default=0.01, ge=0, description="added rotation noise per radian of the step"
    )
    imu_prediction: bool = Field(
        default=True,
        description="with an IMU, its motion since the last scan is the registration's initial "
        "guess, deskew motion and motion prior (else, and without an IMU, constant velocity)",
    )
    imu_deskew: bool = Field(
        default=True,
        description="with an IMU, each point's rotation is deskewed by the gyro's rotation at its "
        "instant (the translation by the predicted motion), not a constant twist over the sweep",
    )
    nonholonomic: bool = Field(
        default=True,
        description="a wheeled vehicle: the predicted motion (guess, deskew, motion prior) moves "
        "only along its forward axis, never sideways or up, so that a sideways slip the scan "
        "does not see (along a row's panel planes) is not carried into the next scan",
    )
    forward_axis: tuple[float, float, float] | None = Field(
        default=None,
        description="the vehicle's forward axis in the LiDAR frame (either sign); null = the "
        "principal direction of the registered steps",
    )
    wheel_origin: tuple[float, float, float] | None = Field(
        default=None,
        description="m: the point the vehicle turns and tilts about (between the rear wheels, on "
        "the ground) in the LiDAR frame: a sensor ahead of it swings sideways in a turn, one on "
        "a mast in a bump, and the predicted motion does too; null = learned from the registered "
        "steps (spins and shaking), the sensor itself until they show it",
    )
    degeneracy_threshold: float = Field(
        default=3.5e-5,
        gt=0,
        description="whitened Hessian eigenvalue per refined point below which a direction counts "
        "as degenerate and its odometry weight is scaled by eigenvalue/threshold (per point, so "
        "that refine_points does not change it; 3.5e-5 is a whitened eigenvalue of 0.2 over the "
        "~5,800 points a simulated row's refinement uses; those rows give 4e-5 to 6e-3)",
    )
    degeneracy_min_weight: float = Field(
        default=0.01, gt=0, le=1, description="the least weight a degenerate direction keeps"
    )


class OdometryConfig(Section):
    """KISS-ICP's parameters, and the odometry factor's noise (per step, grown with motion)."""

    key: ClassVar[str] = "odometry"

    min_range: float = Field(
        default=1.5, ge=0, description="m: closer returns are dropped (the mower itself)"
    )
    max_range: float = Field(default=80.0, gt=0, description="m: farther returns are dropped")
    deskew: bool = Field(default=True, description="motion-compensate with per-point times")
    advanced: OdometryAdvanced = Field(default_factory=OdometryAdvanced, description=ADVANCED)

    @field_validator("max_range")
    @classmethod
    def _beyond_min_range(cls, max_range: float, info: ValidationInfo) -> float:
        """An empty range window would leave every scan without a point to register."""
        min_range = info.data.get("min_range")
        if min_range is not None and max_range <= min_range:
            raise ValueError(f"must be greater than odometry.min_range ({min_range:g} m)")
        return max_range

    def effective_voxel_size(self) -> float:
        voxel = self.advanced.voxel_size
        return voxel if voxel is not None else self.max_range / 100.0
