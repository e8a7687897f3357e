from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest
from typer.testing import CliRunner

from slam.cli import app
from slam.export.synthetic import SyntheticMap
from tests.slam.export.conftest import write_run


def export(*args: str) -> tuple[int, str]:
    result = CliRunner().invoke(app, ["export", *args])
    return result.exit_code, result.output


@pytest.mark.parametrize(
    ("crs", "message"),
    [("EPSG:99999", "not a CRS pyproj knows"), ("EPSG:4326", "not a projected CRS")],
)
def test_a_bad_crs_is_one_line_and_exit_2(
    park_run: Path, tmp_path: Path, crs: str, message: str
) -> None:
    code, output = export(str(park_run), "--out", str(tmp_path / "out"), "--crs", crs)
    assert code == 2
    lines = output.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and crs in lines[0]
    assert not (tmp_path / "out").exists()


def test_a_folder_without_a_map_is_one_line_naming_the_file(tmp_path: Path) -> None:
    (tmp_path / "run").mkdir()
    code, output = export(str(tmp_path / "run"), "--out", str(tmp_path / "out"))
    assert code == 2
    assert output.strip().splitlines() == [
        f"error: {tmp_path / 'run' / 'map.ply'}: not found (a `slam run` folder has map.ply and "
        "map.json)"
    ]


def test_crs_for_a_run_without_gnss_is_refused(park: SyntheticMap, tmp_path: Path) -> None:
    run = write_run(tmp_path / "run", park, None)
    code, output = export(str(run), "--out", str(tmp_path / "out"), "--crs", "EPSG:32633")
    assert code == 2 and "no GNSS origin" in output and "map.json" in output


def test_export_writes_every_file_in_the_chosen_crs(park_run: Path, tmp_path: Path) -> None:
    code, output = export(
        str(park_run),
        "--out",
        str(tmp_path / "out"),
        "--crs",
        "EPSG:25833",
        "--cell",
        "0.5",
        "--no-previews",
    )
    assert code == 0, output
    names = {p.name for p in (tmp_path / "out").iterdir()}
    assert {"map.laz", "dtm.tif", "dsm.tif", "vegetation_height.tif", "intensity.tif"} <= names
    assert {"layout.geojson", "layout_utm.geojson"} <= names
    assert not any(n.endswith(".png") for n in names)
    summary = json.loads((tmp_path / "out" / "export.json").read_text())
    assert summary["crs_code"] == "EPSG:25833"
    assert summary["rasters"]["dtm"]["cell"] == 0.5


def test_pdal_info_reads_the_crs(park_run: Path, tmp_path: Path) -> None:
    pdal = shutil.which("pdal")
    if pdal is None:
        pytest.skip("pdal is not installed (no pip wheel of the PDAL command line exists)")
    code, output = export(str(park_run), "--out", str(tmp_path / "out"), "--no-previews")
    assert code == 0, output
    info = subprocess.run(
        [pdal, "info", "--metadata", str(tmp_path / "out" / "map.laz")],
        capture_output=True,
        text=True,
        check=True,
    )
    metadata = json.loads(info.stdout)["metadata"]
    assert "32633" in json.dumps(metadata["srs"])
