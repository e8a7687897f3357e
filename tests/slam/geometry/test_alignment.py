"""Our Umeyama alignment equals evo's on the cases both solve."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from slam.geometry.alignment import umeyama


# a general fit, points in a plane (a flat park), and a mirror image whose fit must stay a rotation
@pytest.mark.parametrize("case", ["noisy", "flat", "mirrored"])
def test_umeyama_equals_evo(case: str) -> None:
    geometry = pytest.importorskip("evo.core.geometry")
    rng = np.random.default_rng(7)
    src = rng.uniform(-50, 50, (500, 3))
    if case == "flat":
        src[:, 2] = 0.0
    turn = Rotation.from_rotvec(rng.normal(size=3))
    dst = turn.apply(src) + rng.uniform(-100, 100, 3) + rng.normal(0, 0.3, src.shape)
    if case == "mirrored":
        dst[:, 2] *= -1
    r, t = umeyama(src, dst)
    r_evo, t_evo, scale = geometry.umeyama_alignment(src.T, dst.T, with_scale=False)
    assert scale == 1.0
    np.testing.assert_allclose(r.as_matrix(), r_evo, rtol=0, atol=1e-12)
    np.testing.assert_allclose(t, t_evo, rtol=0, atol=1e-9)
    assert np.linalg.det(r.as_matrix()) == pytest.approx(1.0)
