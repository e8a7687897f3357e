"""Rows of tables: tables that share a line across the rows form a row; its centre line runs
through the middles of its tables' short edges. Rows are numbered across (south to north for
east-west rows), tables along each row (west to east): ids r<row>t<table>."""

from __future__ import annotations

import numpy as np

from slam.layout.features import Pole, RowLine, Table


def row_direction(tables: list[Table]) -> np.ndarray:
    """The unit horizontal direction the tables run along, pointing east (or north, for rows
    running north-south)."""
    axes = []
    for t in tables:
        d = (t.corners[1] - t.corners[0])[:2]
        d /= np.linalg.norm(d)
        axes.append(d if d[0] > 1e-9 or (abs(d[0]) <= 1e-9 and d[1] > 0) else -d)
    mean = np.mean(axes, axis=0)
    return mean / np.linalg.norm(mean)


def name_tables(tables: list[Table], row_gap: float = 1.0) -> list[RowLine]:
    """Group the tables into rows (across-row offsets more than `row_gap` apart split them),
    give each its row and id, order them, and return the rows' centre lines."""
    if not tables:
        return []
    along = row_direction(tables)
    across = np.array([-along[1], along[0]])
    offset = np.array([t.centre[:2] @ across for t in tables])
    order = np.argsort(offset)
    row_of = np.zeros(len(tables), np.int64)
    row_of[order] = np.r_[0, np.cumsum(np.diff(offset[order]) > row_gap)]
    rows = []
    for r in range(int(row_of.max()) + 1):
        members = [tables[i] for i in np.flatnonzero(row_of == r)]
        members.sort(key=lambda t: float(t.centre[:2] @ along))
        points = []
        for k, t in enumerate(members):
            t.row, t.id = r, f"r{r}t{k}"
            ends = [(t.corners[0] + t.corners[3]) / 2, (t.corners[1] + t.corners[2]) / 2]
            points += sorted(ends, key=lambda p: p[:2] @ along)
        points = np.array(points)
        centres = np.array([t.centre[:2] @ across for t in members])
        quality = {
            "tables": len(members),
            "lateral_rms": round(float(np.sqrt(np.mean((centres - centres.mean()) ** 2))), 4),
            "length": round(float(np.linalg.norm(points[-1, :2] - points[0, :2])), 3),
        }
        rows.append(RowLine(r, points, [t.id for t in members], quality))
    tables.sort(key=lambda t: (t.row, t.id))
    return rows


def name_poles(poles: list[Pole], tables: list[Table]) -> None:
    """Ids p<k> in order of the table each carries (those under none last), then along the row."""
    if not poles:
        return
    along = row_direction(tables) if tables else np.array([1.0, 0.0])
    rank = {t.id: k for k, t in enumerate(tables)}
    poles.sort(key=lambda p: (rank.get(p.table, len(rank)), float(p.foot[:2] @ along)))
    for k, pole in enumerate(poles):
        pole.id = f"p{k}"
