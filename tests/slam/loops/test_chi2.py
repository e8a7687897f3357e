"""The gates' chi-square bounds are scipy.stats.chi2's quantiles to the bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from slam.loops.chi2 import chi2_quantile


@pytest.mark.parametrize("dof", [1, 2, 4, 6])
def test_chi2_quantile_is_scipys(dof: int) -> None:
    for probability in np.r_[np.linspace(0.01, 0.99, 50), 0.9973, 0.999999]:
        assert chi2_quantile(float(probability), dof) == float(chi2.ppf(probability, dof))
