"""Each filter on hand-made clouds whose answer is known."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from frontends.base import Filter, subset_scan
from frontends.chain import FilterChain, build_chain, chain_from_names, chain_spec
from frontends.registry import available, get_filter
from slam.errors import SlamError
from slam.io.records import Scan

from .lidar_walls import lidar_ground_poles, lidar_walls


def scene(seed: int = 0) -> tuple[Scan, dict[str, np.ndarray]]:
    """Sensor 1 m above gently sloped ground; a tilted panel; two poles; a few outliers."""
    rng = np.random.default_rng(seed)
    r, a = rng.uniform(1.5, 30, 20000), rng.uniform(-np.pi, np.pi, 20000)  # denser near, as a LiDAR
    ground_xy = np.c_[r * np.cos(a), r * np.sin(a)]
    ground = np.c_[ground_xy, -1.0 + 0.03 * ground_xy[:, 0] + rng.normal(0, 0.01, 20000)]
    u, v = rng.uniform(0, 6, 600), rng.uniform(0, 2, 600)
    tilt = np.deg2rad(25)
    panel = np.c_[2 + u, 3 + v * np.cos(tilt), -1 + 0.8 + 0.06 + v * np.sin(tilt)]
    a = rng.uniform(0, 2 * np.pi, 400)
    h = rng.uniform(0.0, 1.0, 400)  # from the ground up to the panel
    px = np.r_[np.full(200, 4.0), np.full(200, 7.0)]
    poles = np.c_[px + 0.025 * np.cos(a), 3.5 + 0.025 * np.sin(a), -1.0 + 0.03 * px + h]
    outliers = np.c_[rng.uniform(-20, 20, (20, 2)), rng.uniform(6, 15, 20)]
    points = np.vstack([ground, panel, poles, outliers])
    labels = {
        "ground": np.arange(20000),
        "panel": np.arange(20000, 20600),
        "pole": np.arange(20600, 21000),
        "outlier": np.arange(21000, 21020),
    }
    return Scan(
        0.0,
        points,
        intensity=np.arange(len(points), dtype=np.float32),
        source_index=np.arange(len(points)),
    ), labels


def test_none_and_crop() -> None:
    """Range limits, and a body box reaching beyond min_range (else it has nothing to drop):
    the ground inside it goes; with the box's floor raised above the ground, the ground under
    the body stays (all three axes bound the box)."""
    scan, _ = scene()
    assert get_filter("none")(scan).all()
    x, y, z = scan.points.T
    r = np.linalg.norm(scan.points, axis=1)
    in_range = (r >= 1.0) & (r <= 10.0)
    under_body = (np.abs(x) <= 3) & (np.abs(y) <= 1)
    assert (in_range & under_body).sum() > 100  # ground returns the box is there to drop
    for floor in (-2.0, -0.5):
        body = {"body_min": (-3, -1, floor), "body_max": (3, 1, 2)}
        keep = get_filter("crop", {"min_range": 1.0, "max_range": 10.0, **body})(scan)
        np.testing.assert_array_equal(keep, in_range & ~(under_body & (z >= floor) & (z <= 2)))
    assert keep[in_range & under_body].all()  # the raised box holds no ground


def test_min_height() -> None:
    scan, lab = scene()
    keep = get_filter("min_height", {"height": 0.5, "mount_height": 1.0})(scan)
    np.testing.assert_array_equal(keep, scan.points[:, 2] >= -0.5)
    assert not keep[lab["ground"][np.abs(scan.points[lab["ground"], 0]) < 10]].any()


def _undulating(sensor_x: float, seed: int = 0) -> tuple[Scan, np.ndarray]:
    """Ground undulating by +-0.3 m over 20 m, stems 0-0.9 m tall on it, seen by a sensor 1 m
    above the ground at `sensor_x`; the points' true height above the ground."""
    rng = np.random.default_rng(seed)

    def terrain(x: np.ndarray) -> np.ndarray:
        return 0.3 * np.sin(2 * np.pi * x / 20)

    ground = rng.uniform(-25, 25, (20000, 2))
    stems = rng.uniform(-25, 25, (20000, 2))
    rise = rng.uniform(0, 0.9, 20000)
    xy = np.r_[ground, stems]
    above = np.r_[rng.normal(0, 0.01, 20000), rise]
    world = np.c_[xy, terrain(xy[:, 0]) + above]
    sensor = np.array([sensor_x, 0.0, terrain(np.array([sensor_x]))[0] + 1.0])
    return Scan(0.0, world - sensor), above


def test_min_height_from_the_local_ground_follows_the_terrain() -> None:
    """The level plane under the sensor cuts the stems at heights that change with where the
    sensor stands; the local ground cuts the same stems wherever it stands, about 0.5 m up."""
    local, plane = [], []
    for sensor_x in (0.0, 5.0, 15.0):  # a slope, a crest, a trough
        scan, above = _undulating(sensor_x)
        for masks, reference in ((local, "local"), (plane, "sensor")):
            masks.append(get_filter("min_height", {"height": 0.5, "reference": reference})(scan))

    def wrong(keep: np.ndarray) -> float:
        return float(((keep & (above < 0.45)) | (~keep & (above >= 0.55))).mean())

    # the lowest return of 3x3 m lies a little below the ground at the point where it slopes
    assert max(wrong(k) for k in local) < 0.04 and min(above[k].min() for k in local) > 0.3
    assert min(np.mean(local[0] == k) for k in local[1:]) > 0.98  # the same stems
    assert max(wrong(k) for k in plane) > 0.2
    assert min(np.mean(plane[0] == k) for k in plane[1:]) < 0.85


def test_min_height_local_ground_is_the_lowest_return_nearby() -> None:
    points = np.array([[0.2, 0.2, -1.0], [0.5, 0.5, 0.0], [1.5, 0.5, -0.2], [9.0, 9.0, 3.0]])
    keep = get_filter("min_height", {"height": 0.5, "reference": "local", "ground_cell": 1.0})(
        Scan(0.0, points)
    )
    # the ground is -1.0 for the first three (the third one cell over), the last point itself
    np.testing.assert_array_equal(keep, [False, True, True, False])


def test_ransac_ground_removes_sloped_ground_and_keeps_structure() -> None:
    scan, lab = scene()
    keep = get_filter("ransac_ground")(scan)
    assert 1 - keep[lab["ground"]].mean() >= 0.97
    assert keep[lab["panel"]].mean() >= 0.99
    assert keep[lab["pole"]].mean() >= 0.85
    # a single plane through the sensor's ground would miss the slope 25 m away: zones do not
    far = lab["ground"][np.abs(scan.points[lab["ground"], 0]) > 20]
    assert 1 - keep[far].mean() >= 0.97


def test_voxel_keeps_one_point_per_voxel() -> None:
    pts = np.array(
        [[0.01, 0.01, 0.0], [0.02, 0.05, 0.0], [0.3, 0.0, 0.0], [0.31, 0.01, 0.0], [5, 5, 5]]
    )
    keep = get_filter("voxel", {"size": 0.2})(Scan(0.0, pts))
    np.testing.assert_array_equal(keep, [True, False, True, False, True])


def test_voxel_keeps_the_first_point_of_every_voxel_of_a_real_sized_scan() -> None:
    """The same points as the lexicographic first-occurrence of each voxel's integer key."""
    points = np.random.default_rng(3).uniform(-60, 60, size=(50_000, 3)) * [1, 1, 0.1]
    keep = get_filter("voxel", {"size": 0.7})(Scan(0.0, points))
    ijk = np.floor(points / 0.7).astype(np.int64)
    _, first = np.unique(ijk, axis=0, return_index=True)
    expected = np.zeros(len(points), bool)
    expected[first] = True
    assert 1000 < keep.sum() < len(points)
    np.testing.assert_array_equal(keep, expected)


def test_random_sample_keeps_its_share_and_repeats_per_stamp() -> None:
    points = np.random.default_rng(5).normal(size=(100_000, 3))
    sample = get_filter("random_sample", {"fraction": 0.99})
    keep = sample(Scan(12.5, points))
    assert abs(keep.mean() - 0.99) < 0.002
    # a new run draws the same points; another scan, or another seed, other ones
    np.testing.assert_array_equal(
        get_filter("random_sample", {"fraction": 0.99})(Scan(12.5, points)), keep
    )
    assert (sample(Scan(12.6, points)) != keep).sum() > 500
    other_seed = get_filter("random_sample", {"fraction": 0.99, "seed": 1})(Scan(12.5, points))
    assert (other_seed != keep).sum() > 500
    assert get_filter("random_sample", {"fraction": 1.0})(Scan(-3.0, points)).all()
    for bad in (0.0, 1.5):
        with pytest.raises(SlamError, match="fraction"):
            get_filter("random_sample", {"fraction": bad})


def test_statistical_outlier_removes_isolated_points() -> None:
    scan, lab = scene()
    keep = get_filter("statistical_outlier", {"neighbors": 10, "std_ratio": 2.0})(scan)
    assert not keep[lab["outlier"]].any() and keep[lab["panel"]].mean() > 0.95


def test_voxel_outlier_preset_keeps_far_poles_and_drops_dust() -> None:
    """A pole 12-18 m out is one column of returns, its neighbours far apart, yet no outlier;
    the preset's outlier step is loose enough to keep it and still drop every stray return (at
    std_ratio 2 it dropped 45% of these poles, and on the simulated serpentine two thirds of
    the poles 10-20 m out, which cost the mapper +254%)."""
    points, labels = lidar_ground_poles()
    (outlier,) = [
        f for f in chain_from_names(["voxel_outlier"]).filters if f.name == "statistical_outlier"
    ]
    keep = outlier(Scan(0.0, points))
    assert keep[labels == 0].mean() > 0.99 and keep[labels == 1].mean() > 0.95
    assert not keep[labels == 2].any()
    strict = get_filter("statistical_outlier", {**outlier.config.model_dump(), "std_ratio": 2.0})
    assert strict(Scan(0.0, points))[labels == 1].mean() < 0.7


def test_chain_applies_in_order_and_maps_back() -> None:
    scan, _ = scene()
    chain = build_chain(["crop", "min_height"])
    keep = chain(scan)
    expected = get_filter("crop")(scan) & get_filter("min_height")(scan)
    np.testing.assert_array_equal(keep, expected)
    report = {r["filter"]: r for r in chain.report()}
    assert report["crop"]["kept_fraction"] == pytest.approx(1.0)
    assert report["min_height"]["kept_fraction"] == pytest.approx(expected.mean())
    sub = subset_scan(scan, keep)
    np.testing.assert_array_equal(sub.intensity, scan.intensity[keep])


class FirstHalf(Filter):
    """Order-sensitive on purpose: keeps the first half of whatever it is given."""

    name = "first_half"

    def keep(self, scan: Scan) -> np.ndarray:
        return np.arange(len(scan)) < len(scan) // 2


def test_chain_order_is_kept() -> None:
    scan = Scan(0.0, np.c_[np.arange(10.0), np.zeros(10), np.zeros(10)])
    crop = get_filter("crop", {"min_range": 4.5})
    a = FilterChain([crop, FirstHalf()])(scan)  # 5..9 survive the crop, then the first half of them
    b = FilterChain([FirstHalf(), crop])(scan)  # 0..4, then nothing is beyond 4.5
    np.testing.assert_array_equal(np.flatnonzero(a), [5, 6])
    assert not b.any()


def test_bad_config_is_named(tmp_path: Path) -> None:
    with pytest.raises(SlamError, match="filter 'ransac_ground': distanse: unknown key"):
        get_filter("ransac_ground", {"distanse": 0.1})
    with pytest.raises(
        SlamError, match="filter 'ransac_ground': distance: Input should be greater than 0"
    ):
        get_filter("ransac_ground", {"distance": -0.1})
    with pytest.raises(SlamError, match="unknown filter 'ransak'"):
        get_filter("ransak")
    bad = tmp_path / "f.yaml"
    bad.write_text("filter:\n  - name: none\n")
    with pytest.raises(SlamError, match="one key, 'filters'"):
        chain_spec(bad)
    bad.write_text("filters:\n  - height: 3\n")
    with pytest.raises(SlamError, match=r"filters\[0\] needs a 'name'"):
        chain_spec(bad)


def test_presets_validate() -> None:
    presets = sorted((Path(__file__).resolve().parents[2] / "configs" / "filters").glob("*.yaml"))
    assert {p.stem for p in presets} >= {"none", "min_height", "ransac_ground"}
    for p in presets:
        assert build_chain(None, p).filters


def test_a_filter_config_file_on_the_command_line(tmp_path: Path) -> None:
    """`--filter my.yaml` is that file's list with its parameters, beside presets and names."""
    spec = tmp_path / "mine.yaml"
    spec.write_text("filters:\n  - name: min_height\n    height: 0.7\n  - name: voxel\n")
    chain = chain_from_names([str(spec), "crop"])
    assert [f.name for f in chain.filters] == ["min_height", "voxel", "crop"]
    assert chain.filters[0].config.height == 0.7
    with pytest.raises(SlamError, match="no such filter config"):
        chain_from_names([str(tmp_path / "missing.yaml")])


def test_third_party_filter_through_entry_points(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pkg = tmp_path / "myfilters.py"
    pkg.write_text(
        "import numpy as np\n"
        "from frontends.base import Filter, FilterConfig\n"
        "class EveryOtherConfig(FilterConfig):\n    phase: int = 0\n"
        "class EveryOther(Filter):\n    name = 'every_other'\n    Config = EveryOtherConfig\n"
        "    def keep(self, scan):\n        return np.arange(len(scan)) % 2 == self.config.phase\n"
    )
    dist = tmp_path / "myfilters-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: myfilters\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(
        "[solarslam.frontends]\nevery_other = myfilters:EveryOther\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    assert "every_other" in available()
    f = get_filter("every_other", {"phase": 1})
    assert isinstance(f, Filter)
    np.testing.assert_array_equal(f(Scan(0.0, np.zeros((4, 3)))), [False, True, False, True])
    sys.modules.pop("myfilters", None)


def solar_rows(seed: int = 1) -> tuple[Scan, dict[str, np.ndarray]]:
    """Two panel rows either side of the sensor, poles beneath them, vegetation and ground."""
    rng = np.random.default_rng(seed)
    tilt = np.deg2rad(25)
    parts, names = [], []

    def add(name: str, pts: np.ndarray) -> None:
        parts.append(pts)
        names.extend([name] * len(pts))

    for y_low in (-3.15, 1.35):  # low edges of the rows south and north of the corridor
        u, v = rng.uniform(-15, 15, 3000), rng.uniform(0, 2, 3000)
        add("panel", np.c_[u, y_low + v * np.cos(tilt), -1 + 0.8 + v * np.sin(tilt)])
        for x in np.arange(-14, 15, 4.0):
            for y in (y_low + 0.36, y_low + 1.45):
                a, h = rng.uniform(0, 2 * np.pi, 25), rng.uniform(0.0, 0.85, 25)
                add("pole", np.c_[x + 0.025 * np.cos(a), y + 0.025 * np.sin(a), -1 + h])
    r, a = rng.uniform(1.5, 25, 8000), rng.uniform(-np.pi, np.pi, 8000)
    add("ground", np.c_[r * np.cos(a), r * np.sin(a), rng.normal(-1, 0.01, 8000)])
    add("vegetation", np.c_[rng.uniform(-15, 15, (6000, 2)), -1 + rng.uniform(0, 1.1, 6000)])
    points = np.vstack(parts)
    labels = np.array(names)
    return Scan(0.0, points), {n: np.flatnonzero(labels == n) for n in set(names)}


def test_panel_pole_keeps_both_rows_and_their_poles() -> None:
    scan, lab = solar_rows()
    keep = get_filter("panel_pole")(scan)
    panel = lab["panel"]
    for side in (scan.points[panel, 1] < 0, scan.points[panel, 1] > 0):  # both rows, not one
        assert keep[panel[side]].mean() >= 0.95
    assert keep[lab["pole"]].mean() >= 0.8
    dropped = np.r_[lab["ground"], lab["vegetation"]]
    assert 1 - keep[dropped].mean() >= 0.97


def test_panel_pole_keeps_hidden_rows_poles_not_posts() -> None:
    """Beyond the north row, a row whose panels it hides: that row's pole is kept; a 2 m fence
    post, taller than any panel, is not."""
    scan, lab = solar_rows()
    rng = np.random.default_rng(7)
    a = rng.uniform(0, 2 * np.pi, (2, 40))
    pole = np.c_[2 + 0.025 * np.cos(a[0]), 6.2 + 0.025 * np.sin(a[0]), rng.uniform(-1, -0.1, 40)]
    post = np.c_[-6 + 0.025 * np.cos(a[1]), 9 + 0.025 * np.sin(a[1]), rng.uniform(-1, 1, 40)]
    keep = get_filter("panel_pole")(Scan(0.0, np.vstack([scan.points, pole, post])))
    n = len(scan)
    assert keep[n : n + 40].mean() >= 0.9
    assert not keep[n + 40 :].any()


def hillside_rows(seed: int = 2) -> tuple[Scan, dict[str, np.ndarray]]:
    """Two panel rows on a 6% grade along them and 4% across, on plumb poles, grass up to
    1.1 m; the mower stands in the corridor on a bump, pitched 5 degrees beyond the grade, and
    its IMU gives gravity."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    grade_x, grade_y, tilt = 0.06, 0.04, np.deg2rad(25)

    def ground(xy: np.ndarray) -> np.ndarray:
        return grade_x * xy[:, 0] + grade_y * xy[:, 1] - 1.0

    parts, names = [], []

    def add(name: str, pts: np.ndarray) -> None:
        parts.append(pts)
        names.extend([name] * len(pts))

    for y_low in (-3.15, 1.35):  # the tables' low edges, 0.8 m above the ground, follow it
        x, v = rng.uniform(-15, 15, 3000), rng.uniform(0, 2, 3000)
        low_edge = ground(np.c_[x, np.full(x.size, y_low)]) + 0.8
        add("panel", np.c_[x, y_low + v * np.cos(tilt), low_edge + v * np.sin(tilt)])
        for px in np.arange(-14, 15, 4.0):
            for py in (y_low + 0.36, y_low + 1.45):
                foot = ground(np.array([[px, py]]))[0]
                top = ground(np.array([[px, y_low]]))[0] + 0.8 + (py - y_low) * np.tan(tilt)
                a, z = rng.uniform(0, 2 * np.pi, 25), rng.uniform(foot, top - 0.05, 25)
                add("pole", np.c_[px + 0.025 * np.cos(a), py + 0.025 * np.sin(a), z])
    r, a = rng.uniform(1.5, 25, 8000), rng.uniform(-np.pi, np.pi, 8000)
    xy = np.c_[r * np.cos(a), r * np.sin(a)]
    add("ground", np.c_[xy, ground(xy) + rng.normal(0, 0.01, 8000)])
    xy = rng.uniform(-15, 15, (6000, 2))
    add("vegetation", np.c_[xy, ground(xy) + rng.uniform(0, 1.1, 6000)])
    pitch = np.arctan(grade_x) + np.deg2rad(5)
    to_world = Rotation.from_euler("xy", [np.arctan(grade_y), -pitch])
    labels = np.array(names)
    scan = Scan(
        0.0, to_world.inv().apply(np.vstack(parts)), gravity=to_world.inv().apply([0, 0, -1])
    )
    return scan, {n: np.flatnonzero(labels == n) for n in set(names)}


@pytest.mark.parametrize("seed", [2, 3])
def test_panel_pole_on_a_hillside(seed: int) -> None:
    """Pitched beyond the grade, the sensor's own plane puts the far panels low and tilts the
    poles; heights above the local ground and poles along gravity keep them. Measured from
    the sensor's plane, the far panels fall under the height gate."""
    scan, lab = hillside_rows(seed)
    keep = get_filter("panel_pole")(scan)
    assert keep[lab["panel"]].mean() >= 0.97
    assert keep[lab["pole"]].mean() >= 0.9
    dropped = np.r_[lab["ground"], lab["vegetation"]]
    assert 1 - keep[dropped].mean() >= 0.98
    from_sensor_plane = get_filter("panel_pole", {"reference": "sensor"})(scan)
    assert from_sensor_plane[lab["panel"]].mean() < 0.9


@pytest.mark.parametrize("seed", [0, 2])
def test_panel_pole_finds_no_panel_in_a_canopy(seed: int) -> None:
    """Grass 1.2 m high all round the sensor, densest near it as a LiDAR sees it: planes cut
    through it hold many returns but as many just behind them; a panel is opaque."""
    rng = np.random.default_rng(seed)
    r, a = 8 * np.sqrt(rng.uniform(0.02, 1, 30000)), rng.uniform(-np.pi, np.pi, 30000)
    grass = np.c_[r * np.cos(a), r * np.sin(a), -1 + rng.uniform(0, 1.2, 30000)]
    assert get_filter("panel_pole")(Scan(0.0, grass)).mean() < 0.005


def test_panel_pole_config_is_checked() -> None:
    with pytest.raises(SlamError, match="tilt_max_deg must exceed tilt_min_deg"):
        get_filter("panel_pole", {"tilt_min_deg": 30, "tilt_max_deg": 20})


def test_min_height_levels_itself_with_gravity() -> None:
    """The sensor pitched 8 degrees on flat ground: without gravity, far ground looks high (or
    low); with the IMU's gravity, the height threshold holds everywhere."""
    from scipy.spatial.transform import Rotation

    from slam.config.input import InputConfig
    from slam.io.gravity import attach_gravity
    from slam.io.records import ImuSample

    rng = np.random.default_rng(5)
    world = np.c_[rng.uniform(-20, 20, (4000, 2)), np.full(4000, -1.0)]  # ground, sensor at 1 m
    world = np.vstack([world, np.c_[rng.uniform(-20, 20, (500, 2)), np.full(500, 0.0)]])  # 1 m high
    tilt = Rotation.from_euler("y", 8, degrees=True)  # sensor-to-world
    scan = Scan(10.0, tilt.inv().apply(world))
    imu = [
        ImuSample(9.8 + 0.01 * k, np.zeros(3), tilt.inv().apply([0, 0, 9.81])) for k in range(20)
    ]
    records = list(attach_gravity([*imu, scan], InputConfig()))
    np.testing.assert_allclose(records[-1].gravity, tilt.inv().apply([0, 0, -1]), atol=1e-9)
    f = get_filter("min_height", {"height": 0.5, "mount_height": 1.0})
    truth = np.r_[np.zeros(4000, bool), np.ones(500, bool)]
    assert np.array_equal(f(records[-1]), truth)
    scan.gravity = None
    assert not np.array_equal(f(scan), truth)  # unlevelled, the tilt misleads it


def test_statistical_outlier_per_range_keeps_a_far_wall() -> None:
    """Raw neighbour distances call a LiDAR's far returns outliers (where, as in a scan, the
    near returns are most); per range they are not."""
    pts, is_far, is_stray = lidar_walls(near=(5.0, 45.0), far=(60.0, 5.0))
    scan = Scan(0.0, pts)
    raw = get_filter("statistical_outlier", {"neighbors": 20, "std_ratio": 2.0})(scan)
    ranged = get_filter(
        "statistical_outlier", {"neighbors": 20, "std_ratio": 2.0, "reference_range": 10.0}
    )(scan)
    assert raw[is_far].mean() < 0.5
    assert ranged[is_far].mean() > 0.95 and ranged[~is_far & ~is_stray].mean() > 0.95
    assert ranged[is_stray].mean() < 0.2
    flat = get_filter("statistical_outlier", {"reference_range": 10.0, "range_exponent": 0.0})(scan)
    np.testing.assert_array_equal(flat, raw)  # exponent 0: raw distances
