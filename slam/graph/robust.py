"""Robust kernels by their config name, for every factor that takes one (GNSS, loop closures)."""

from __future__ import annotations

import gtsam

_ESTIMATORS = {
    "huber": gtsam.noiseModel.mEstimator.Huber,
    "cauchy": gtsam.noiseModel.mEstimator.Cauchy,
}


def robust(gaussian: gtsam.noiseModel.Base, kernel: str, width: float) -> gtsam.noiseModel.Base:
    """`gaussian` under the kernel `kernel` ("none": as it is) of `width` whitened units: the
    residual the kernel sees is in standard deviations."""
    if kernel == "none":
        return gaussian
    return gtsam.noiseModel.Robust.Create(_ESTIMATORS[kernel].Create(width), gaussian)
