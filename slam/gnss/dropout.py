"""GNSS outages imposed on a recording, for studies of how the mapper copes without GNSS.

`--gnss-dropout SPEC` may be repeated; a fix is dropped when any rule drops it (a union of outages).
Dropped fixes are withheld from the mapper only: the evaluation still sees them. The forms:

- `time:A-B`: from A to B seconds after the first scan, `[A, B)`; `time:A-` to the end.
- `region:FILE.geojson`: no GNSS inside the file's WGS84 polygons (say, a polygon over the rows for
  "GNSS only at the row ends").
- `keep:FILE.geojson`: GNSS only inside the polygons.
- `periodic:P/D[@PHASE]`: every P seconds, D without GNSS (see `Periodic`).

Files are read once, when the spec is parsed; relative paths are taken from the current directory.
A fix exactly on a polygon's edge (or a hole's) is outside it, as shapely's `contains_xy` has it.
shapely tests 1e6 fixes against a park (a ring of 400 vertices, 60 holes) in 0.15 s, a tenth of
the time of matplotlib's `Path.contains_points`, with the same answers off the edges. The GeoJSON
is walked here, not by `shapely.geometry.shape`: that reads no FeatureCollection, and its errors
name no feature or ring.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import shapely

from slam.errors import SlamError

EXPECTED = "expected time:A-B, region:FILE, keep:FILE or periodic:P/D"
_NUMBER = r"\s*(\d+(?:\.\d*)?|\.\d+)\s*"  # unsigned seconds; a sign would clash with the '-'
_TIME = re.compile(rf"^{_NUMBER}-(?:{_NUMBER})?$")
_PERIODIC = re.compile(rf"^{_NUMBER}/{_NUMBER}(?:@{_NUMBER})?$")


class DropoutRule(Protocol):
    """One outage: `name` is the spec it came from, `dropped` marks the fixes it withholds."""

    name: str

    def dropped(self, t: np.ndarray, lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
        """Per fix, True when withheld; t in seconds since the first scan, lat/lon in degrees."""
        ...


def _inputs(
    t: np.ndarray, lat: np.ndarray, lon: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Float arrays of one common shape, so that every rule answers in that shape."""
    arrays = np.broadcast_arrays(
        np.asarray(t, np.float64), np.asarray(lat, np.float64), np.asarray(lon, np.float64)
    )
    return arrays[0], arrays[1], arrays[2]


@dataclass(frozen=True)
class TimeWindow:
    """No GNSS for `start <= t < end` (end may be infinite)."""

    name: str
    start: float
    end: float

    def dropped(self, t: np.ndarray, lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
        t, _, _ = _inputs(t, lat, lon)
        return (t >= self.start) & (t < self.end)


@dataclass(frozen=True)
class Periodic:
    """Periods of `period` seconds start at t = `phase` (and every `period` before and after it);
    in each, the first `period - off` seconds have GNSS and the last `off` seconds do not. So
    `periodic:60/30` has GNSS for 0-30 s, none for 30-60 s, GNSS again from 60 s: a run starts with
    GNSS, as a mapper needs to anchor itself. `@PHASE` shifts the pattern later by PHASE seconds."""

    name: str
    period: float
    off: float
    phase: float = 0.0

    def dropped(self, t: np.ndarray, lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
        t, _, _ = _inputs(t, lat, lon)
        within = np.mod(t - self.phase, self.period)
        return np.isfinite(t) & (within >= self.period - self.off)


@dataclass(frozen=True)
class Area:
    """The union of a GeoJSON file's polygons; coordinates are treated as a plane in degrees, which
    is exact enough at the scale of a park (no antimeridian or polar areas)."""

    source: Path
    polygons: tuple[shapely.Polygon, ...]

    def contains(self, lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
        """Per point, True inside a polygon: never on an edge, never for a non-finite position."""
        lat, lon = np.broadcast_arrays(np.asarray(lat, np.float64), np.asarray(lon, np.float64))
        inside = np.zeros(lat.shape, bool)
        for polygon in self.polygons:  # one at a time: overlapping polygons stay a union
            inside |= shapely.contains_xy(polygon, lon, lat)
        return inside


@dataclass(frozen=True)
class AreaRule:
    """`region:` drops fixes inside the area, `keep:` those outside it. A fix without a finite
    position is never dropped here: the mapper rejects it anyway, and the counts stay about the
    study."""

    name: str
    area: Area
    keep: bool

    def dropped(self, t: np.ndarray, lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
        _, lat, lon = _inputs(t, lat, lon)
        inside = self.area.contains(lat, lon)
        if not self.keep:
            return inside
        return ~inside & np.isfinite(lat) & np.isfinite(lon)


def parse_dropout(spec: str) -> DropoutRule:
    """One `--gnss-dropout` spec as a rule; a `SlamError` naming the spec when it is malformed."""
    name = spec.strip()
    kind, colon, arg = name.partition(":")
    kind = kind.strip().lower()
    if not colon or kind not in ("time", "region", "keep", "periodic"):
        raise SlamError(f"unknown GNSS dropout {name!r} ({EXPECTED})")
    if kind == "time":
        return _parse_time(name, arg)
    if kind == "periodic":
        return _parse_periodic(name, arg)
    if not arg.strip():
        raise SlamError(f"GNSS dropout {name!r}: no file given ({kind}:FILE.geojson)")
    return AreaRule(name, read_area(Path(arg.strip()).expanduser(), name), keep=kind == "keep")


def _parse_time(name: str, arg: str) -> TimeWindow:
    match = _TIME.match(arg)
    if not match:
        raise SlamError(
            f"GNSS dropout {name!r}: expected time:A-B or time:A- "
            "(A, B seconds from the first scan, e.g. time:30-90)"
        )
    start = float(match[1])
    end = math.inf if match[2] is None else float(match[2])
    if start >= end:
        raise SlamError(f"GNSS dropout {name!r}: start {start:g} s is not before end {end:g} s")
    return TimeWindow(name, start, end)


def _parse_periodic(name: str, arg: str) -> Periodic:
    match = _PERIODIC.match(arg)
    if not match:
        raise SlamError(
            f"GNSS dropout {name!r}: expected periodic:P/D or periodic:P/D@PHASE "
            "(every P seconds, D of them without GNSS, e.g. periodic:60/30)"
        )
    period, off = float(match[1]), float(match[2])
    phase = 0.0 if match[3] is None else float(match[3])
    if period <= 0:
        raise SlamError(f"GNSS dropout {name!r}: the period must be positive, not {period:g} s")
    if off <= 0:
        raise SlamError(f"GNSS dropout {name!r}: the outage must be positive, not {off:g} s")
    if off > period:
        raise SlamError(
            f"GNSS dropout {name!r}: the outage of {off:g} s is longer than the period of "
            f"{period:g} s"
        )
    return Periodic(name, period, off, phase)


def read_area(path: Path, spec: str) -> Area:
    """The polygons of a GeoJSON file (Polygon, MultiPolygon, Feature, FeatureCollection,
    GeometryCollection; other geometries are ignored); errors name the spec and the file."""

    def fail(what: str) -> SlamError:
        return SlamError(f"GNSS dropout {spec!r}: {path}: {what}")

    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise fail("no such file") from exc
    except IsADirectoryError as exc:
        raise fail("is a folder, not a GeoJSON file") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise fail(f"cannot be read ({exc.__class__.__name__})") from exc
    try:
        document = json.loads(text)
    except json.JSONDecodeError as exc:
        raise fail(f"not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from exc
    try:
        polygons = tuple(_polygons(document, "the file"))
    except _GeoJsonError as exc:
        raise fail(str(exc)) from exc
    if not polygons:
        raise fail("no Polygon or MultiPolygon in the file")
    return Area(path, polygons)


class _GeoJsonError(Exception):
    """A malformed GeoJSON member, with where it is; becomes a SlamError naming the file."""


def _polygons(obj: Any, where: str) -> list[shapely.Polygon]:
    if not isinstance(obj, dict):
        raise _GeoJsonError(f"{where} is not a GeoJSON object")
    kind = obj.get("type")
    if kind == "FeatureCollection":
        features = _member(obj, "features", list, where)
        return [p for i, f in enumerate(features) for p in _polygons(f, f"feature {i}")]
    if kind == "Feature":
        geometry = obj.get("geometry")
        return [] if geometry is None else _polygons(geometry, f"{where}'s geometry")
    if kind == "GeometryCollection":
        geometries = _member(obj, "geometries", list, where)
        return [p for i, g in enumerate(geometries) for p in _polygons(g, f"{where}, geometry {i}")]
    if kind == "Polygon":
        return [_polygon(_member(obj, "coordinates", list, where), f"{where} (Polygon)")]
    if kind == "MultiPolygon":
        parts = _member(obj, "coordinates", list, where)
        return [
            _polygon(rings, f"{where} (MultiPolygon), polygon {i}") for i, rings in enumerate(parts)
        ]
    if kind in ("Point", "MultiPoint", "LineString", "MultiLineString"):
        return []
    raise _GeoJsonError(f"{where} has an unknown GeoJSON type {kind!r}")


def _member(obj: dict, key: str, kind: type, where: str) -> Any:
    value = obj.get(key)
    if not isinstance(value, kind):
        raise _GeoJsonError(f"{where} ({obj.get('type')}) has no {key!r} list")
    return value


def _polygon(rings: Any, where: str) -> shapely.Polygon:
    if not isinstance(rings, list) or not rings:
        raise _GeoJsonError(f"{where} has no rings")
    shell, *holes = (_ring(ring, f"{where}, ring {i}") for i, ring in enumerate(rings))
    return shapely.Polygon(shell, holes)


def _ring(ring: Any, where: str) -> np.ndarray:
    """A linear ring's lon/lat positions (M, 2); RFC 7946 asks for 4 positions or more, the last
    repeating the first (shapely closes an unclosed ring rather than refusing it)."""
    if not isinstance(ring, list):
        raise _GeoJsonError(f"{where} is not a list of positions")
    if len(ring) < 4:
        raise _GeoJsonError(
            f"{where} has {len(ring)} positions (a ring needs at least 4, the first repeated last)"
        )
    if not all(isinstance(p, list) and len(p) >= 2 for p in ring):
        raise _GeoJsonError(f"{where} has a position that is not [lon, lat]")
    try:
        lonlat = np.array([p[:2] for p in ring], np.float64)
    except (TypeError, ValueError) as exc:
        raise _GeoJsonError(f"{where} has a position that is not [lon, lat] numbers") from exc
    if not np.isfinite(lonlat).all():
        raise _GeoJsonError(f"{where} has a non-finite coordinate")
    if (np.abs(lonlat[:, 0]) > 180).any() or (np.abs(lonlat[:, 1]) > 90).any():
        raise _GeoJsonError(
            f"{where} has coordinates outside [-180, 180] x [-90, 90] "
            "(GeoJSON is WGS84 [lon, lat] in degrees, not projected metres)"
        )
    return lonlat


@dataclass(frozen=True)
class GnssDropout:
    """The union of the `--gnss-dropout` rules; empty (and false) when none were given."""

    rules: tuple[DropoutRule, ...] = ()

    @classmethod
    def from_specs(cls, specs: Sequence[str]) -> GnssDropout:
        """Parse every spec; a spec given twice counts once."""
        rules: dict[str, DropoutRule] = {}
        for spec in specs:
            rule = parse_dropout(spec)
            rules.setdefault(rule.name, rule)
        return cls(tuple(rules.values()))

    @property
    def specs(self) -> list[str]:
        return [rule.name for rule in self.rules]

    def __bool__(self) -> bool:
        return bool(self.rules)

    def first_rule(self, t: np.ndarray, lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
        """Per fix, the index in `rules` of the first rule that drops it, or -1 when it is kept."""
        t, lat, lon = _inputs(t, lat, lon)
        first = np.full(t.shape, -1, np.int64)
        for i, rule in enumerate(self.rules):
            first[(first < 0) & rule.dropped(t, lat, lon)] = i
        return first

    def dropped(self, t: np.ndarray, lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
        """Per fix, True when any rule withholds it."""
        return self.first_rule(t, lat, lon) >= 0

    def reasons(self, t: np.ndarray, lat: np.ndarray, lon: np.ndarray) -> list[str | None]:
        """Per fix (flattened), the spec of the first rule that drops it, None when kept."""
        names = self.specs
        return [None if i < 0 else names[i] for i in self.first_rule(t, lat, lon).ravel()]

    def counts(self, t: np.ndarray, lat: np.ndarray, lon: np.ndarray) -> dict[str, int]:
        """Fixes dropped per spec (each fix counted for its first rule only), every spec listed."""
        first = self.first_rule(t, lat, lon).ravel()
        hits = np.bincount(first[first >= 0], minlength=len(self.rules))
        return {name: int(n) for name, n in zip(self.specs, hits, strict=True)}
