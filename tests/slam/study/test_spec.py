from __future__ import annotations

from pathlib import Path

import pytest

from slam.errors import SlamError
from slam.study.cells import ROWS, bag_plans, bags_in, cells, gnss_scenarios
from slam.study.spec import load_spec

REPO = Path(__file__).resolve().parents[3]


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_example_specs_load_and_expand() -> None:
    thesis = load_spec(REPO / "configs" / "studies" / "thesis.yaml")
    plans = bag_plans(thesis)
    assert [p.name for p in plans] == ["row_low", "row_high"]
    assert all(
        p.entry.simulate is not None and thesis.resolve(p.entry.simulate).exists() for p in plans
    )
    grid = cells(plans, thesis, gnss_scenarios(thesis))
    assert len(grid) == 2 * 4 * 2
    assert len({c.id for c in grid}) == len(grid)
    dropout = load_spec(REPO / "configs" / "studies" / "gnss_dropout.yaml")
    lengths = [s.outage_seconds for s in gnss_scenarios(dropout) if s.outage is not None]
    assert lengths == [10, 20, 40, 80, 160]


def test_gnss_scenarios_expand_to_dropout_rules(tmp_path: Path) -> None:
    spec = load_spec(
        write(
            tmp_path / "s.yaml",
            "name: s\nbags: [{simulate: sim.yaml}]\n"
            "gnss:\n  - none\n  - all\n  - {name: ends, outside: rows}\n"
            "  - {name: keep, dropout: ['keep:zone.geojson'], periodic: 60/20}\n"
            "  - {name: out, outages: [20, 10], outage_start: 5}\n",
        )
    )
    by_name = {s.name: s for s in gnss_scenarios(spec)}
    assert list(by_name) == ["none", "all", "ends", "keep", "out_10s", "out_20s"]
    assert not by_name["none"].enabled and by_name["all"].rules == ()
    assert by_name["ends"].dropout_specs(Path("/p/rows.geojson"), "b") == ["region:/p/rows.geojson"]
    with pytest.raises(SlamError, match="b: GNSS scenario ends needs the bag's rows.geojson"):
        by_name["ends"].dropout_specs(None, "b")
    assert by_name["keep"].rules == ("keep:zone.geojson", "periodic:60/20")
    assert by_name["out_10s"].rules == ("time:5-15",) and by_name["out_10s"].outage == (5, 15)
    assert ROWS not in by_name["out_20s"].rules[0]


def test_seeds_and_folders_of_bags(tmp_path: Path) -> None:
    bags = tmp_path / "bags"
    (bags / "ros2_bag").mkdir(parents=True)
    (bags / "ros2_bag" / "metadata.yaml").write_text("x")
    (bags / "a.bag").write_bytes(b"")
    (bags / "notes.txt").write_text("")
    assert [p.name for p in bags_in(bags)] == ["a.bag", "ros2_bag"]
    spec = load_spec(
        write(
            tmp_path / "s.yaml",
            "name: s\nseeds: [1, 2]\nbags:\n  - {path: bags}\n  - {name: row, simulate: r.yaml}\n",
        )
    )
    plans = bag_plans(spec)
    assert [(p.name, p.seed) for p in plans] == [
        ("a", None), ("ros2_bag", None), ("row-seed1", 1), ("row-seed2", 2),
    ]  # fmt: skip
    assert plans[0].path == (bags / "a.bag").resolve()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "name: s\nbags: [{simulate: a.yaml, path: b.bag}]\n",
            "exactly one of 'path' and 'simulate'",
        ),
        ("name: s\nbags: [{simulate: a.yaml}]\nfilterz: [none]\n", "filterz: unknown key"),
        ("name: s\nbags: []\n", "bags: List should have at least 1 item"),
        ("- just a list\n", "a study spec is a mapping"),
        ("name: s\nbags: [{path: nowhere}]\n", "nowhere: no such bag or folder"),
        ("name: s\nbags: [{simulate: a.yaml}, {simulate: a.yaml}]\n", r"bag names repeat \(a\)"),
    ],
)
def test_bad_specs_name_the_problem(tmp_path: Path, text: str, message: str) -> None:
    path = write(tmp_path / "bad.yaml", text)
    with pytest.raises(SlamError, match=message):
        bag_plans(load_spec(path))


def test_missing_spec_file(tmp_path: Path) -> None:
    with pytest.raises(SlamError, match="no such study spec"):
        load_spec(tmp_path / "none.yaml")
