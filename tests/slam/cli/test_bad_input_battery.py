"""Rarer bad input (GNSS fixes that disagree or have negative variances, repeated stamps,
malformed point fields and times, unreadable trajectory lines): each is named in one line, or
skipped, counted and warned about, and never mapped."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from slam.config import GnssConfig
from slam.config.gnss import GnssAdvanced
from slam.config.input import InputConfig, TimeFieldConfig
from slam.errors import SlamError
from slam.gnss.fixes import fix_covariance
from slam.gnss.gate import UNREACHABLE, gate_fixes
from tests.slam.cli.test_cli_bad_input import _bag_with_cloud, assert_one_line_error, run
from tests.slam.cli.test_cli_bad_input_more import _tum
from tests.slam.gnss.test_gnss_outliers import drive, moved
from tests.slam.gnss.test_gnss_selection import fix
from tests.slam.io.test_time_units import OFFSETS, decode


def test_fixes_that_all_disagree_keep_none_and_give_no_origin() -> None:
    """Scattered garbage, each fix a kilometre from the one before: no fix is confirmed by
    another, so none can be the origin or a reference epoch."""
    t, lla = drive()
    rng = np.random.default_rng(0)
    scattered = np.array([moved(p, *rng.uniform(-5e3, 5e3, 2)) for p in lla[:20]])
    gate = gate_fixes(t[:20], scattered, np.full(20, 0.03))
    assert gate.reasons == [UNREACHABLE] * 20 and gate.origin is None


def test_a_lone_fix_is_kept() -> None:
    """One fix has no other to disagree with."""
    t, lla = drive()
    gate = gate_fixes(t[:1], lla[:1], np.full(1, 0.03))
    assert gate.reasons == [None] and gate.origin == 0


@pytest.mark.parametrize("variance", [-4.0, -1.0])
def test_a_negative_covariance_is_weighed_as_unknown(variance: float) -> None:
    """A negative variance is no measurement of precision: the fix gets default_std (the gate
    already treats it as unknown), not the min_std floor, the highest weight there is."""
    bad = fix(0.0, 0.0)
    bad.covariance = np.diag([variance, variance, variance])
    config = GnssConfig(advanced=GnssAdvanced(default_std=0.08))
    assert fix_covariance(bad, config) == pytest.approx(np.eye(3) * 0.08**2)


def test_evaluate_counts_rows_that_repeat_a_stamp(tmp_path: Path) -> None:
    """Two poses at one instant contradict each other: the later row is skipped, counted and
    warned about, not silently dropped (unsorted rows are only sorted: nothing is lost)."""
    ref, est = tmp_path / "ref.txt", tmp_path / "est.txt"
    _tum(ref)
    rows = _tum(est)
    rows = np.r_[rows[20:], rows[:20], rows[[7]] + [0, 5.0, 5.0, 5.0, 0, 0, 0, 0]]
    np.savetxt(est, rows)
    out = tmp_path / "out"
    result = run(
        "evaluate", str(est), "-r", str(ref), "--out", str(out), "--align", "none", "--no-plots"
    )
    assert result.exit_code == 0, result.output
    warnings = [line for line in result.output.splitlines() if line.startswith("warning:")]
    assert warnings == [f"warning: {est}: skipped 1 rows repeating an earlier row's stamp"]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["estimate_excluded"] == {"repeated_stamp_rows": 1}
    assert metrics["global_error"]["max"] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("field", ["x", "t", "reflectivity", "ring"])
def test_a_used_field_with_several_values_per_point_is_named(tmp_path: Path, field: str) -> None:
    """count > 1 gives a field an array per point: no coordinate, time, intensity or ring (it
    once reached the compiled compaction as a 2-D array: a numba traceback)."""
    path = tmp_path / "count.bag"

    def widen(msg: object) -> None:
        (f,) = [f for f in msg.fields if f.name == field]
        f.count = 2

    _bag_with_cloud(path, widen)
    assert_one_line_error(
        run("info", str(path)), "count.bag", "topic '/points'", f"field '{field}'", "count 2"
    )


def test_used_fields_that_overlap_are_named(tmp_path: Path) -> None:
    """x declared float64 at offset 0 spans y's bytes: every x would be garbage, silently."""
    path = tmp_path / "overlap.bag"
    _bag_with_cloud(path, lambda m: setattr(m.fields[0], "datatype", 8))
    assert_one_line_error(
        run("info", str(path)), "overlap.bag", "topic '/points'", "fields 'x'", "'y' overlap"
    )


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_point_times_are_counted_not_a_span_of_nan(bad: float) -> None:
    """Times of NaN or inf are no unit's values: the error says how many there are (the span
    of NaN it gave before named nothing), whether or not a unit is configured."""
    values = OFFSETS.copy()
    values[::10] = bad
    for config in (InputConfig(), InputConfig(time_field=TimeFieldConfig(name="time", scale=1))):
        with pytest.raises(SlamError) as error:
            decode(("time", "f4"), values, config)
        text = str(error.value)
        assert "field 'time'" in text and "NaN or inf in 20 of 200 points" in text
        assert "input.time_field" in text and "nan" not in text


@pytest.mark.parametrize(
    "body,fragment",
    [
        ("1 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 1 9\n", "line 4 has 9 columns, line 3 8"),
        ("1 0 0 0 0 0 0 1\n2 0 abc 0 0 0 0 1\n", "line 4 holds a value that is not a number"),
    ],
)
def test_an_unreadable_trajectory_line_is_named_by_the_files_own_number(
    tmp_path: Path, body: str, fragment: str
) -> None:
    """Comments and blank lines count: the error names the line an editor shows."""
    path = tmp_path / "est.txt"
    path.write_text("# timestamp tx ty tz qx qy qz qw\n\n" + body)
    result = run("evaluate", str(path), "--reference", str(path), "--out", str(tmp_path / "e"))
    assert_one_line_error(result, "est.txt", fragment)
