"""The pictures of docs/gis.md: the synthetic park (slam/export/synthetic.py) exported as
`slam export` does, its raster previews, and map.laz's classes from above and from the side.

    python scripts/docs_gis.py
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import laspy  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from slam.export import classes as cls  # noqa: E402
from slam.export.exporter import export_map  # noqa: E402
from slam.export.run_map import run_map  # noqa: E402
from slam.export.synthetic import synthetic_park  # noqa: E402
from slam.io.figures import save_figure  # noqa: E402
from slam.outputs.map_json import write_map_json  # noqa: E402
from slam.outputs.ply import write_map_ply  # noqa: E402

IMAGES = ROOT / "docs" / "images"
COLOURS = {
    cls.UNCLASSIFIED: "black",
    cls.GROUND: "tan",
    cls.LOW_VEGETATION: "yellowgreen",
    cls.MEDIUM_VEGETATION: "forestgreen",
    cls.HIGH_VEGETATION: "darkgreen",
    cls.PANEL: "royalblue",
    cls.POLE: "red",
}


def class_picture(laz: Path, path: Path) -> None:
    las = laspy.read(laz)
    xyz = np.column_stack([las.x, las.y, las.z])
    classes = np.asarray(las.classification)
    fig = Figure(figsize=(10, 9))
    top, side = fig.add_subplot(3, 1, (1, 2)), fig.add_subplot(3, 1, 3)
    across = np.abs(xyz[:, 0] - (xyz[:, 0].min() + 9.0)) < 0.3  # a slice across the rows
    for code, colour in COLOURS.items():
        mine = classes == code
        if mine.any():
            top.scatter(*xyz[mine, :2].T, s=0.2, c=colour, label=f"{code} {cls.NAMES[code]}")
            side.scatter(xyz[mine & across, 1], xyz[mine & across, 2], s=2, c=colour)
    top.set_title("map.laz classes from above")
    top.set_aspect("equal")
    top.legend(markerscale=20, fontsize=8, loc="upper right")
    side.set_title("a 0.6 m slice across two rows (northing against height)")
    side.set_aspect("equal")
    south = xyz[:, 1].min()
    side.set_xlim(south + 2.0, south + 16.0)
    for ax in (top, side):
        ax.ticklabel_format(useOffset=False, style="plain")
    save_figure(fig, path)


def main() -> None:
    park = synthetic_park(size=(60.0, 40.0), rows=4)
    with tempfile.TemporaryDirectory() as scratch:
        run, out = Path(scratch) / "run", Path(scratch) / "gis"
        run.mkdir()
        stamps = 1.7e9 + np.arange(len(park.points)) * 1e-4
        write_map_ply(run / "map.ply", park.points, park.intensity, stamps)
        write_map_json(
            run / "map.json",
            frame="enu",
            origin=(52.5, 13.4, 40.0),
            voxel_size=0.1,
            points=park.points,
        )
        export_map(run_map(run), out)
        for name in ("dtm", "dsm", "vegetation_height", "intensity"):
            shutil.copy(out / f"{name}.png", IMAGES / f"gis_{name}.png")
        class_picture(out / "map.laz", IMAGES / "gis_classes.png")
    print(f"wrote {IMAGES}/gis_*.png")


if __name__ == "__main__":
    main()
