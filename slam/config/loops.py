"""Config section for loop closure: which submap pairs are tried, how a closure is verified, and
the noise of the factor it becomes."""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field

from slam.config.section import ADVANCED, Section


class LoopAdvanced(BaseModel):
    """Which submap pairs are tried, how a closure is verified, and its factor's noise."""

    model_config = ConfigDict(extra="forbid")

    min_time_gap: float = Field(
        default=30.0, ge=0, description="s between the two anchors (not the same pass)"
    )
    min_distance_gap: float = Field(
        default=30.0, ge=0, description="m travelled between the two anchors (not neighbours)"
    )
    search_radius: float = Field(
        default=8.0, ge=0, description="m: anchors this far apart horizontally, plus the gate"
    )
    uncertainty_scale: float = Field(
        default=2.0,
        gt=0,
        description="multiplier on the graph's relative sigmas for the search and the gate (the "
        "odometry sigmas are calibrated on straight rows; turns and fast drives drift more)",
    )
    gate: float = Field(
        default=3.0,
        gt=0,
        description="sigmas of the relative uncertainty searched and accepted (the verification "
        "gate is chi-square on yaw and translation, at the probability of +-gate sigmas in 1-D)",
    )
    place_density_resolution: float = Field(
        default=0.5, gt=0, description="m: cell of MapClosures' bird's-eye density image"
    )
    place_density_threshold: float = Field(
        default=0.05, ge=0, lt=1, description="density below which a cell counts as empty"
    )
    place_hamming_threshold: int = Field(
        default=50, ge=1, le=256, description="largest Hamming distance of matched ORB features"
    )
    place_min_inliers: int = Field(
        default=5, ge=3, description="RANSAC inliers a MapClosures match needs to be a candidate"
    )
    max_candidates: int = Field(
        default=3, ge=1, description="target submaps tried per query submap, nearest first"
    )
    until_closed: bool = Field(
        default=True,
        description="skip a query submap's farther targets once a nearer one closed it (each "
        "target holds its submap's neighbours: the next shares two of its three submaps)",
    )
    target_voxel: float = Field(default=0.25, gt=0, description="m: target downsampling")
    query_voxel: float = Field(default=0.4, gt=0, description="m: query downsampling")
    max_query_points: int = Field(
        default=4000, ge=100, description="query points registered (a random subset beyond)"
    )
    iterations: int = Field(default=30, ge=1, description="ICP iterations per stage, at most")
    convergence: float = Field(
        default=1e-5,
        gt=0,
        description="ICP stops once an iteration changes its fitness and its RMSE by less",
    )
    inlier_distance: float = Field(
        default=0.3, gt=0, description="m: a registered query point this close lies on the target"
    )
    overlap_distance: float = Field(
        default=2.0,
        gt=0,
        description="m: a query point this close to any target point is in the shared region",
    )
    ground_height: float = Field(
        default=0.3,
        ge=0,
        description="m above the lowest point of its 2 m cell: ground, registered but not scored "
        "(it fits at any shift, so it would hide which row matched)",
    )
    min_overlap: float = Field(
        default=0.3, ge=0, le=1, description="fraction of query points in the shared region"
    )
    min_fitness: float = Field(
        default=0.6,
        ge=0,
        le=1,
        description="fraction of the shared, non-ground query points within inlier_distance",
    )
    max_rmse: float = Field(
        default=0.1, gt=0, description="m: RMS point-to-plane distance of the inliers"
    )
    ambiguity_ratio: float = Field(
        default=0.9,
        gt=0,
        le=1,
        description="a distinct solution inside the gate scoring this fraction of the best's "
        "fitness makes the closure ambiguous",
    )
    distinct_distance: float = Field(
        default=1.0, gt=0, description="m: solutions farther apart than this are distinct"
    )
    hypothesis_spacing: float = Field(
        default=1.5,
        gt=0,
        description="m: grid of horizontal starting offsets inside the gate (also the first ICP "
        "stage's correspondence distance, so that the grid's cells are covered)",
    )
    max_hypotheses: int = Field(
        default=25, ge=1, description="starting offsets tried, the most likely first"
    )
    sigma_rotation: float = Field(default=0.01, gt=0, description="rad: closure factor, per axis")
    sigma_translation: float = Field(default=0.1, gt=0, description="m: idem")
    degenerate_ratio: float = Field(
        default=0.05,
        gt=0,
        le=1,
        description="a direction whose registration information (whitened by the sigmas) is "
        "below this fraction of the firmest direction's is loosened in proportion (along a row)",
    )
    min_weight: float = Field(
        default=0.001, gt=0, le=1, description="the least weight a loosened direction keeps"
    )
    consistency_probability: float = Field(
        default=0.999,
        gt=0,
        le=1,
        description="a closure whose residual on the solution with every closure fails the "
        "chi-square test (6 axes, its own information) at this probability is dropped, the worst "
        "first, and the graph solved again (1: none is dropped)",
    )
    kernel: Literal["cauchy", "huber"] = Field(
        default="cauchy", description="robust kernel of the closure factor"
    )
    kernel_width: float = Field(
        default=2.0, gt=0, description="robust kernel width in standard deviations"
    )


class LoopConfig(Section):
    """Candidates from the estimate and its uncertainty; verification that rejects a closure that
    lands one row over (every row of a solar park looks the same)."""

    key: ClassVar[str] = "loops"

    enabled: bool = Field(default=True, description="search for loop closures between submaps")
    place_recognition: bool = Field(
        default=False,
        description="also take candidates from MapClosures' density-map features, wherever the "
        "estimate puts them (needs pip install 'solarslam[map_closures]'; verified like the rest)",
    )
    advanced: LoopAdvanced = Field(default_factory=LoopAdvanced, description=ADVANCED)
