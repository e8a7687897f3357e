"""From the run's local frame to the export's CRS: local ENU (metres from the GNSS origin) to
WGS84 latitude, longitude and ellipsoidal height (pymap3d), then to a projected CRS (pyproj);
by default the UTM zone of the origin. A run without GNSS stays in its local frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymap3d
import pyproj
from pyproj.exceptions import CRSError

from slam.errors import SlamError

WGS84_3D = pyproj.CRS.from_epsg(4979)  # latitude, longitude, ellipsoidal height


def utm_crs(latitude: float, longitude: float) -> pyproj.CRS:
    """The WGS84 UTM zone holding (latitude, longitude) (EPSG 326zz north, 327zz south)."""
    zone = int(np.floor((longitude + 180.0) / 6.0)) % 60 + 1
    return pyproj.CRS.from_epsg((32600 if latitude >= 0 else 32700) + zone)


def parse_crs(text: str, flag: str = "--crs") -> pyproj.CRS:
    """The projected CRS `text` names (EPSG:32633, a WKT or PROJ string), in metres; errors
    name it after `flag` (none: the text alone)."""
    given = f"{flag} {text}" if flag else text
    try:
        crs = pyproj.CRS.from_user_input(text)
    except CRSError:
        raise SlamError(f"{given}: not a CRS pyproj knows (e.g. EPSG:32633)") from None
    if not crs.is_projected:
        raise SlamError(f"{given}: {crs.name} is not a projected CRS (rasters need metres)")
    unit = crs.axis_info[0].unit_name if crs.axis_info else ""
    if unit not in ("metre", "meter"):
        raise SlamError(f"{given}: {crs.name} is in {unit or 'unknown units'}, not metres")
    return crs


@dataclass(frozen=True)
class Georeference:
    """Where the map's local coordinates go: `crs` None keeps them local (no GNSS origin)."""

    origin: tuple[float, float, float] | None  # latitude, longitude (deg), altitude (m)
    crs: pyproj.CRS | None

    @classmethod
    def for_run(
        cls, origin: tuple[float, float, float] | None, crs_text: str | None
    ) -> Georeference:
        """The run's georeference: `crs_text` (--crs), else the origin's UTM zone."""
        if origin is None:
            if crs_text is not None:
                raise SlamError(
                    f"--crs {crs_text}: the run has no GNSS origin (map.json origin is null); "
                    "leave --crs out to export in the local frame"
                )
            return cls(None, None)
        crs = parse_crs(crs_text) if crs_text is not None else utm_crs(origin[0], origin[1])
        return cls(origin, crs)

    @property
    def georeferenced(self) -> bool:
        return self.crs is not None

    def to_crs(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) local points in the export CRS: easting, northing, ellipsoidal height."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if self.crs is None or self.origin is None:
            return points.copy()
        lat, lon, h = pymap3d.enu2geodetic(points[:, 0], points[:, 1], points[:, 2], *self.origin)
        x, y, z = _transformer(self.crs).transform(lon, lat, h)
        return np.column_stack([x, y, z])


_TRANSFORMERS: dict[str, pyproj.Transformer] = {}


def _transformer(crs: pyproj.CRS) -> pyproj.Transformer:
    """WGS84 (lon, lat, h) to `crs`, built once per CRS (building one takes milliseconds)."""
    key = crs.to_wkt()
    if key not in _TRANSFORMERS:
        _TRANSFORMERS[key] = pyproj.Transformer.from_crs(WGS84_3D, crs, always_xy=True)
    return _TRANSFORMERS[key]
