"""Per-point time fields: the unit and origin come from the values (one sweep spans about one
sweep period; absolute times lie near the stamp), whatever the field's type; values that fit no
unit are one error naming `input.time_field`."""

from __future__ import annotations

import numpy as np
import pytest

from slam.config.input import InputConfig, TimeFieldConfig
from slam.errors import SlamError
from slam.io.scan_decoding import decode_pointcloud2
from tests.bagmaker import scene_cloud, typestore

TS = typestore("ros2")
STAMP = 1_700_000_000.25
OFFSETS = np.linspace(0.0, 0.1, 200)  # seconds since the sweep start
XYZ = np.random.default_rng(0).uniform(2, 20, (200, 3))

# (name, numpy code, raw values): each driver convention, and the ones once misread
FORMATS = {
    "ouster_uint32_ns": ("t", "u4", np.round(OFFSETS * 1e9)),
    "velodyne_float32_s": ("time", "f4", OFFSETS),
    "hesai_float64_s_absolute": ("timestamp", "f8", STAMP + OFFSETS),
    "float64_ns_absolute": ("timestamp", "f8", np.round((STAMP + OFFSETS) * 1e9)),
    "uint32_us": ("t", "u4", np.round(OFFSETS * 1e6)),
    "float64_ms": ("time", "f8", OFFSETS * 1e3),
    "float64_ns_absolute_named_t": ("t", "f8", np.round((STAMP + OFFSETS) * 1e9)),
}


def decode(field: tuple[str, str], values: np.ndarray, config: InputConfig | None = None):
    msg = scene_cloud(TS, STAMP, XYZ, field, values)
    return decode_pointcloud2(msg, config or InputConfig(), "run.bag: topic '/points'")


@pytest.mark.parametrize("fmt", FORMATS)
def test_unit_and_origin_are_decided_from_the_values(fmt: str) -> None:
    name, code, values = FORMATS[fmt]
    scan = decode((name, code), values)
    assert scan.sweep_start == pytest.approx(STAMP, abs=1e-6)
    np.testing.assert_allclose(scan.time, OFFSETS, atol=2e-6)


def test_values_that_fit_no_unit_name_the_setting_and_the_span() -> None:
    """Offsets spanning 4e9 units (4 s as nanoseconds, more as any other unit) are no sweep."""
    with pytest.raises(SlamError) as error:
        decode(("t", "u4"), np.linspace(0.0, 4e9, 200))
    text = str(error.value)
    assert "topic '/points'" in text and "'t'" in text and "input.time_field" in text
    assert "span" in text and "\n" not in text


def test_a_configured_time_field_is_honoured_and_checked() -> None:
    values = np.round(OFFSETS * 1e6)  # microseconds, in a field named like Ouster's nanoseconds
    config = InputConfig(time_field=TimeFieldConfig(name="t", scale=1e-6))
    np.testing.assert_allclose(decode(("t", "u4"), values, config).time, OFFSETS, atol=1e-6)
    wrong = InputConfig(time_field=TimeFieldConfig(name="t", scale=1.0))
    with pytest.raises(
        SlamError, match=r"input\.time_field 't' read with scale 1 .* span of 100000 s"
    ):
        decode(("t", "u4"), values, wrong)


def test_a_sweep_stamped_at_its_end_keeps_its_offsets() -> None:
    scan = decode(("t", "u4"), np.round(OFFSETS * 1e6), InputConfig(stamp_marks="end"))
    assert scan.sweep_start == pytest.approx(STAMP - 0.1, abs=1e-6)
    np.testing.assert_allclose(scan.time, OFFSETS, atol=1e-6)
