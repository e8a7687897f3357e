"""Which fixes the mapper uses, with what weight, where in time, and why the others are not."""

from __future__ import annotations

import numpy as np
import pymap3d
import pytest

from slam.config import GnssConfig
from slam.config.gnss import GnssAdvanced
from slam.gnss.dropout import GnssDropout
from slam.gnss.fixes import fix_covariance, select_fixes
from slam.io.records import (
    COVARIANCE_TYPE_DIAGONAL_KNOWN,
    COVARIANCE_TYPE_UNKNOWN,
    STATUS_FIX,
    STATUS_GBAS_FIX,
    STATUS_NO_FIX,
    GnssFix,
)

ORIGIN = (48.3, 11.6, 480.0)


def fix(
    stamp: float, east: float, north: float = 0.0, std: float = 0.02, status: int = STATUS_GBAS_FIX
) -> GnssFix:
    lat, lon, alt = pymap3d.enu2geodetic(east, north, 0.0, *ORIGIN)
    cov = np.diag([std**2, std**2, (1.5 * std) ** 2])
    return GnssFix(
        stamp, lat, lon, alt, status, covariance=cov, covariance_type=COVARIANCE_TYPE_DIAGONAL_KNOWN
    )


SCANS = np.arange(0.0, 10.0, 0.1) + 0.05  # scan stamps between the fixes' 10 Hz epochs


def test_every_fix_is_counted_with_its_reason() -> None:
    fixes = [fix(t, t) for t in np.arange(0.0, 10.0, 0.1)]
    fixes[10] = fix(1.0, 1.0, std=0.3)  # RTK float
    fixes[20] = fix(2.0, 2.0, status=STATUS_NO_FIX)
    fixes[30] = fix(3.0, 3.0, status=STATUS_FIX - 1)
    fixes[40].latitude = float("nan")
    unknown = fix(4.1, 4.1)
    unknown.covariance_type = COVARIANCE_TYPE_UNKNOWN
    fixes[41] = unknown
    config = GnssConfig(origin=ORIGIN)
    sel = select_fixes(fixes, SCANS, config)
    assert sel.reasons["std above 0.1 m"] == 1
    assert sel.reasons["no position"] == 3  # NO_FIX, status -1, NaN
    assert sel.reasons["no covariance, gnss.advanced.default_std above 0.1 m"] == 1
    assert sel.reasons["outside the scans' time"] == 1  # t = 0.0 comes before the first scan
    assert sel.reasons["used"] == len(sel.measurements) == 100 - 6
    assert sum(sel.reasons.values()) == len(fixes)


def test_fixes_land_between_the_scans_around_them_in_enu() -> None:
    sel = select_fixes([fix(0.52, 3.0, 4.0)], SCANS, GnssConfig(origin=ORIGIN))
    (m,) = sel.measurements
    assert m.index == 4 and m.alpha == pytest.approx(0.7)  # between 0.45 and 0.55
    np.testing.assert_allclose(m.enu, [3.0, 4.0, 0.0], atol=1e-6)


def test_a_fix_on_a_scan_snaps_to_its_node() -> None:
    sel = select_fixes([fix(0.8504, 1.0), fix(0.9496, 1.0)], SCANS, GnssConfig(origin=ORIGIN))
    assert [(m.index, m.alpha) for m in sel.measurements] == [(8, 0.0), (8, 1.0)]


def test_weight_is_the_variance_with_a_floor_and_inflated_for_correlation() -> None:
    config = GnssConfig(origin=ORIGIN, advanced=GnssAdvanced(min_std=0.01, correlation_time=0.0))
    np.testing.assert_allclose(
        np.diag(fix_covariance(fix(0, 0, std=0.04), config)), [0.0016, 0.0016, 0.0036]
    )
    np.testing.assert_allclose(
        np.diag(fix_covariance(fix(0, 0, std=0.001), config))[:2], [1e-4, 1e-4]
    )
    fixes = [fix(t, t, std=0.02) for t in np.arange(0.1, 9.0, 0.1)]
    alone = select_fixes(fixes, SCANS, config).measurements[0].covariance
    together = select_fixes(
        fixes, SCANS, GnssConfig(origin=ORIGIN, advanced=GnssAdvanced(correlation_time=1.0))
    )
    np.testing.assert_allclose(together.measurements[0].covariance, 10 * alone, rtol=1e-6)


def test_origin_is_the_first_good_fix_whatever_the_dropout() -> None:
    fixes = [fix(0.1, 99.0, std=0.5), fix(0.2, 5.0), fix(0.3, 6.0)]
    dropout = GnssDropout.from_specs(["time:0-1"])
    sel = select_fixes(fixes, SCANS, GnssConfig(), dropout)
    lat, lon, _ = pymap3d.enu2geodetic(5.0, 0.0, 0.0, *ORIGIN)
    assert sel.origin[:2] == pytest.approx((lat, lon))
    assert sel.measurements == [] and sel.reasons["dropout time:0-1"] == 3
