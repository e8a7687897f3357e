"""Closures checked against the graph they join: each verified closure is measured on the
solution with all of them, and the one the rest of the graph disagrees with most is dropped
while it fails a chi-square test, the graph solved again without it.

Verification judges a closure alone, against the estimate before any closure; a solution slid
along a row of panels can pass it (a good fit, inside a loose gate) and still contradict the
other closures of the same place. The robust kernel already weakens such a closure's pull;
dropping it keeps it out of the trajectory and out of the count of accepted closures.
"""

from __future__ import annotations

import gtsam
import numpy as np

from slam.config.loops import LoopAdvanced
from slam.graph.pose_graph import PoseGraph, Solution
from slam.loops.chi2 import chi2_quantile
from slam.loops.closure import INCONSISTENT, LoopClosure, LoopRejection
from slam.loops.factor import closure_factor, closure_information
from slam.loops.search import LoopSearch


def closure_residual(closure: LoopClosure, poses: np.ndarray, config: LoopAdvanced) -> float:
    """Whitened residual (sigmas, all six axes) of the closure at `poses`, under the closure's
    own information: what its factor's Gaussian part would cost without the robust kernel."""
    measured = gtsam.Pose3(closure.relative)
    solved = gtsam.Pose3(np.linalg.solve(poses[closure.i], poses[closure.j]))
    xi = gtsam.Pose3.Logmap(measured.between(solved))
    return float(np.sqrt(max(xi @ closure_information(closure, config) @ xi, 0.0)))


def solve_with_closures(
    graph: PoseGraph, solution: Solution, search: LoopSearch, config: LoopAdvanced
) -> Solution:
    """Add the accepted closures and solve; while the worst closure's residual fails the test
    at `config.consistency_probability`, move it to the rejections and solve without it."""
    bound = float(np.sqrt(chi2_quantile(config.consistency_probability, 6)))
    factors = {id(c): closure_factor(c, config) for c in search.accepted}
    for closure in search.accepted:
        graph.add_factor(factors[id(closure)])
    start = solution
    graph.start_from(start)
    solution = graph.optimize()
    while search.accepted:
        residuals = [closure_residual(c, solution.poses, config) for c in search.accepted]
        worst = int(np.argmax(residuals))
        if residuals[worst] <= bound:
            break
        closure = search.accepted.pop(worst)
        graph.remove_factor(factors[id(closure)])
        search.rejected.append(_rejection(closure, residuals[worst]))
        graph.start_from(start)
        solution = graph.optimize()
    return solution


def _rejection(closure: LoopClosure, residual: float) -> LoopRejection:
    return LoopRejection(
        closure.i,
        closure.j,
        INCONSISTENT,
        fitness=closure.fitness,
        overlap=closure.overlap,
        rmse=closure.rmse,
        shift=closure.shift,
        mahalanobis=closure.mahalanobis,
        residual=residual,
        relative=closure.relative,
    )
