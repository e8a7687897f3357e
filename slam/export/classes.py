"""The point classes of the exported map, ASPRS LAS 1.4 codes, in one place.

2-5 are the standard ASPRS classes; 64-67 lie in the user range (64-255). `NAMES` is what the
LAZ's classification lookup VLR and the docs call each class (15 ASCII characters at most, the
VLR's limit).
"""

from __future__ import annotations

UNCLASSIFIED = 1  # below the ground, or in no other class
GROUND = 2
LOW_VEGETATION = 3  # above the ground band, under LOW_VEGETATION_TOP
MEDIUM_VEGETATION = 4  # up to MEDIUM_VEGETATION_TOP
HIGH_VEGETATION = 5  # higher
PANEL = 64
POLE = 65
DYNAMIC = 66  # a moving object; the mapper's remove_moving takes them out of the map
RAIL = 67  # the bright rails under the panels, on the poles' tops

LOW_VEGETATION_TOP = 0.25  # m above the ground
MEDIUM_VEGETATION_TOP = 1.0  # m above the ground

NAMES: dict[int, str] = {
    UNCLASSIFIED: "unclassified",
    GROUND: "ground",
    LOW_VEGETATION: "low vegetation",
    MEDIUM_VEGETATION: "mid vegetation",
    HIGH_VEGETATION: "high vegetation",
    PANEL: "panel",
    POLE: "pole",
    DYNAMIC: "dynamic",
    RAIL: "rail",
}

VEGETATION = (LOW_VEGETATION, MEDIUM_VEGETATION, HIGH_VEGETATION)
