"""Where the layout's local ENU metres go on Earth: WGS84 longitude/latitude, a projected CRS (the
origin's UTM zone by default), or nowhere (the local frame, for runs without GNSS)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymap3d
from pyproj import CRS, Transformer

from slam.export.georef import parse_crs, utm_crs

Origin = tuple[float, float, float]  # lat, lon (deg), ellipsoidal height (m) of ENU's (0, 0, 0)


@dataclass(frozen=True)
class Frame:
    """Coordinates of one output: ENU points (N, 3) to (N, 3) in it and back. In WGS84 they are
    longitude, latitude (deg) and ellipsoidal height; in a projected CRS easting, northing (m) and
    ellipsoidal height; in the local frame the ENU metres themselves."""

    origin: Origin | None
    crs: CRS | None  # None: WGS84 geographic when there is an origin, else the local frame

    @classmethod
    def wgs84(cls, origin: Origin | None) -> Frame:
        return cls(origin, None)

    @classmethod
    def projected(cls, origin: Origin | None, crs: str | None = None) -> Frame:
        """A projected CRS by name ('EPSG:32632', ...), or the origin's UTM zone."""
        if origin is None:
            return cls(None, None)
        return cls(origin, utm_crs(origin[0], origin[1]) if crs is None else parse_crs(crs))

    @property
    def georeferenced(self) -> bool:
        return self.origin is not None

    @property
    def name(self) -> str:
        if self.origin is None:
            return "local ENU (not georeferenced)"
        if self.crs is None:
            return "EPSG:4326"
        epsg = self.crs.to_epsg()
        return f"EPSG:{epsg}" if epsg is not None else self.crs.name

    def _projector(self, inverse: bool = False) -> Transformer:
        source, target = CRS.from_epsg(4326), self.crs
        if inverse:
            source, target = target, source
        return Transformer.from_crs(source, target, always_xy=True)

    def from_enu(self, enu: np.ndarray) -> np.ndarray:
        enu = np.atleast_2d(np.asarray(enu, dtype=np.float64))
        if self.origin is None:
            return enu.copy()
        lat, lon, h = (
            np.ravel(v) for v in pymap3d.enu2geodetic(enu[:, 0], enu[:, 1], enu[:, 2], *self.origin)
        )
        if self.crs is None:
            return np.c_[lon, lat, h]
        x, y = _transform(self._projector(), lon, lat)
        return np.c_[x, y, h]

    def to_enu(self, coords: np.ndarray) -> np.ndarray:
        coords = np.atleast_2d(np.asarray(coords, dtype=np.float64))
        if self.origin is None:
            return coords.copy()
        lon, lat = coords[:, 0], coords[:, 1]
        if self.crs is not None:
            lon, lat = _transform(self._projector(inverse=True), coords[:, 0], coords[:, 1])
        h = coords[:, 2] if coords.shape[1] > 2 else np.full(len(coords), self.origin[2])
        e, n, u = pymap3d.geodetic2enu(lat, lon, h, *self.origin)
        return np.c_[e, n, u]


def _transform(
    transformer: Transformer, a: np.ndarray, b: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """pyproj on arrays; one point as scalars (pyproj takes a one-element array for a scalar)."""
    a, b = np.ravel(a), np.ravel(b)
    if a.size == 1:
        x, y = transformer.transform(float(a[0]), float(b[0]))
        return np.array([x]), np.array([y])
    x, y = transformer.transform(a, b)
    return np.asarray(x), np.asarray(y)
