from __future__ import annotations

import csv
from pathlib import Path

from slam.study.tables import summary_markdown, write_tables


def row(
    bag: str,
    filt: str,
    gnss: str,
    mean: float,
    outage: float | None = None,
    end: float | None = None,
) -> dict:
    return {
        "cell": f"{bag}__{filt}__{gnss}", "bag": bag, "filter": filt, "gnss": gnss, "outage_s": outage,
        "status": "ok", "mean_m": mean, "final_m": 2 * mean, "outage_end_m": end, "error": "",
    }  # fmt: skip


def test_ranking_is_relative_to_none_within_each_bag_and_scenario() -> None:
    rows = [
        row("a", "none", "all", 0.10), row("a", "min_height", "all", 0.05), row("a", "panel_pole", "all", 0.30),
        row("b", "none", "all", 1.00), row("b", "min_height", "all", 1.50), row("b", "panel_pole", "all", 2.00),
    ]  # fmt: skip
    text = summary_markdown(rows, "t")
    assert "| a | all | 1 | min_height | 0.050 | 0.100 | -50% |" in text
    assert "| b | all | 3 | panel_pole | 2.000 | 4.000 | +100% |" in text
    overall = text.split("**Overall**")[1]
    # min_height: (0.5 + 1.5) / 2 = 1.00x; panel_pole: (3 + 2) / 2 = 2.50x; none 1.00x
    assert "| 3 | panel_pole | 2.50x |" in overall
    assert overall.index("panel_pole") > overall.index("min_height")


def test_outage_table_and_failed_cells(tmp_path: Path) -> None:
    rows = [
        row("a", "none", "out_10s", 0.2, 10, 0.3), row("a", "none", "out_40s", 0.5, 40, None),
        {"cell": "a__x__all", "bag": "a", "filter": "x", "gnss": "all", "outage_s": None,
         "status": "failed", "error": "SlamError: x: no such filter"},
    ]  # fmt: skip
    csv_path, md_path, summary_path = write_tables(rows, tmp_path, "t")
    with open(csv_path) as f:
        table = list(csv.DictReader(f))
    assert [r["status"] for r in table] == ["ok", "ok", "failed"]
    assert table[2]["error"] == "SlamError: x: no such filter"
    assert "- `a__x__all`: SlamError: x: no such filter" in md_path.read_text()
    summary = summary_path.read_text()
    assert "2 of 3 cells finished" in summary
    assert "| a | none | 0.200 / 0.400 / 0.300 | 0.500 / 1.000 / n/a |" in summary
