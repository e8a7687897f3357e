"""Quantiles of the chi-square distribution, the bounds of the loop closures' Mahalanobis gates:
from scipy.special, as scipy.stats.chi2 computes them, without importing scipy.stats (a second
of start-up for every run)."""

from __future__ import annotations

from scipy.special import gammaincinv


def chi2_quantile(probability: float, dof: int) -> float:
    """The value a chi-square variable of `dof` degrees of freedom stays below with
    `probability`: scipy.stats.chi2.ppf, to the bit."""
    return float(2 * gammaincinv(dof / 2, probability))
