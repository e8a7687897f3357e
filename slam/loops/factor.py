"""The loop closure in the pose graph: a between-factor with the registration's information under
a robust kernel."""

from __future__ import annotations

import gtsam
import numpy as np
from gtsam.symbol_shorthand import X

from slam.config.loops import LoopAdvanced
from slam.graph.robust import robust
from slam.loops.closure import LoopClosure


def closure_sigmas(config: LoopAdvanced) -> np.ndarray:
    """The configured closure sigmas, in GTSAM's (rotation, translation) order."""
    return np.r_[[config.sigma_rotation] * 3, [config.sigma_translation] * 3]


def closure_information(closure: LoopClosure, config: LoopAdvanced) -> np.ndarray:
    """The closure factor's 6x6 information: the registration's, else the configured sigmas."""
    if closure.information is not None:
        return closure.information
    return np.diag(1.0 / closure_sigmas(config) ** 2)


def closure_noise(config: LoopAdvanced, information: np.ndarray) -> gtsam.noiseModel.Base:
    """The closure's information under the robust kernel: a closure that survived verification
    but still disagrees with the rest of the graph pulls only weakly."""
    gaussian = gtsam.noiseModel.Gaussian.Information(information)
    return robust(gaussian, config.kernel, config.kernel_width)


def closure_factor(closure: LoopClosure, config: LoopAdvanced) -> gtsam.BetweenFactorPose3:
    return gtsam.BetweenFactorPose3(
        X(closure.i),
        X(closure.j),
        gtsam.Pose3(closure.relative),
        closure_noise(config, closure_information(closure, config)),
    )
