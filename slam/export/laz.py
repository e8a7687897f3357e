"""`map.laz`: LAS 1.4, point format 6, compressed by lazrs, written a chunk at a time.

Coordinates are stored as integers of `SCALE` (1 mm) from offsets at whole metres below the
map's lowest corner, so millimetres survive. The CRS goes in the OGC WKT VLR (the global
encoding's WKT bit set); a map in its local frame has none, and its system identifier says
so. The classes are named in the LAS 1.4 classification lookup VLR.
"""

from __future__ import annotations

from pathlib import Path
from types import TracebackType

import laspy
import numpy as np
from laspy.vlrs.known import ClassificationLookupVlr

from slam import __version__
from slam.export.classes import NAMES
from slam.export.georef import Georeference

SCALE = 0.001  # m
GPS_EPOCH_UNIX = 315964800.0  # 1980-01-06 in Unix seconds
GPS_LEAP_SECONDS = 18.0  # GPS ahead of UTC since 2017
ADJUSTED_GPS_OFFSET = 1e9  # LAS stores standard GPS time less a billion seconds
SYSTEM_GEOREFERENCED = "solarslam SLAM map"
SYSTEM_LOCAL = "solarslam LOCAL frame, no CRS"


def is_unix_time(stamps: np.ndarray) -> bool:
    """Stamps after 1980 in Unix seconds (a recording's clock), not seconds from its start."""
    return stamps.size > 0 and bool(np.nanmin(stamps) > GPS_EPOCH_UNIX)


def gps_time(stamps: np.ndarray, unix: bool) -> np.ndarray:
    """LAS GPS time: adjusted standard GPS time for Unix stamps, else the stamps as they are."""
    if not unix:
        return np.asarray(stamps, dtype=np.float64)
    return (
        np.asarray(stamps, dtype=np.float64)
        - GPS_EPOCH_UNIX
        + GPS_LEAP_SECONDS
        - ADJUSTED_GPS_OFFSET
    )


def classification_lookup() -> ClassificationLookupVlr:
    """The LAS 1.4 classification lookup VLR: per class, its code and name."""
    lookup = ClassificationLookupVlr()
    for code, name in NAMES.items():
        lookup[code] = name
    return lookup


def las_header(georef: Georeference, lower: np.ndarray, unix_stamps: bool) -> laspy.LasHeader:
    """The header of a map whose lowest corner (export CRS) is `lower`."""
    header = laspy.LasHeader(point_format=6, version="1.4")
    header.scales = np.full(3, SCALE)
    header.offsets = np.floor(np.asarray(lower, dtype=np.float64))
    header.generating_software = f"solarslam {__version__}"
    header.system_identifier = SYSTEM_GEOREFERENCED if georef.georeferenced else SYSTEM_LOCAL
    header.global_encoding.gps_time_type = (
        laspy.header.GpsTimeType.STANDARD if unix_stamps else laspy.header.GpsTimeType.WEEK_TIME
    )
    if georef.crs is not None:
        header.add_crs(georef.crs)
    header.vlrs.append(classification_lookup())
    return header


class LazWriter:
    """Appends chunks of points to a LAZ file; use as a context manager."""

    def __init__(self, path: Path, header: laspy.LasHeader) -> None:
        self.header = header
        self._writer = laspy.open(
            path, mode="w", header=header, do_compress=True, laz_backend=laspy.LazBackend.Lazrs
        )

    def write(
        self,
        xyz: np.ndarray,
        intensity: np.ndarray | None,
        gps: np.ndarray | None,
        classes: np.ndarray,
    ) -> None:
        """One chunk: coordinates in the export CRS, intensity, GPS time, ASPRS class."""
        record = laspy.ScaleAwarePointRecord.zeros(len(xyz), header=self.header)
        record.x, record.y, record.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
        if intensity is not None:
            record.intensity = np.clip(np.rint(intensity), 0, 65535).astype(np.uint16)
        if gps is not None:
            record.gps_time = gps
        record.classification = classes
        one = np.ones(len(xyz), np.uint8)  # a map point merges returns: no order is known
        record.return_number = one
        record.number_of_returns = one
        self._writer.write_points(record)

    def __enter__(self) -> LazWriter:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self._writer.close()
