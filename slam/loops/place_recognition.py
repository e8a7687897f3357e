"""Place recognition with MapClosures (Gupta et al., "Effectively Detecting Loop Closures using
Point Cloud Density Maps", ICRA 2024): each submap becomes a bird's-eye density image whose ORB
features are matched against every earlier submap's, and a 2D RANSAC on the matches gives the
relative pose.

It proposes closures the estimate cannot: after drift larger than the search radius, or where
the uncertainty is underestimated. MapClosures drops features that recur inside their own map, so
in a park of identical rows it proposes little, and what it proposes can still be a row over:
every proposal goes through `loops.verify` and its aliasing guard like any other candidate.

Optional: `pip install 'solarslam[map_closures]'`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slam.config.loops import LoopAdvanced
from slam.errors import SlamError
from slam.graph.submaps import Submap


@dataclass
class PlaceMatch:
    i: int  # earlier (reference) submap's anchor node
    j: int  # later (query) submap's anchor node
    relative: np.ndarray  # 4x4: node j in node i's frame, from the density maps
    inliers: int  # RANSAC inliers among the matched features


def place_matches(submaps: list[Submap], config: LoopAdvanced) -> list[PlaceMatch]:
    """Every submap, in order, matched against the earlier ones; matches with at least
    `place_min_inliers` inliers (MapClosures itself skips the three previous submaps)."""
    try:
        from map_closures.config import MapClosuresConfig
        from map_closures.map_closures import MapClosures
    except ImportError as exc:
        raise SlamError(
            "loops.place_recognition needs MapClosures: pip install 'solarslam[map_closures]'"
        ) from exc
    closures = MapClosures(
        MapClosuresConfig(
            density_map_resolution=config.place_density_resolution,
            density_threshold=config.place_density_threshold,
            hamming_distance_threshold=config.place_hamming_threshold,
            inliers_threshold=config.place_min_inliers,
        )
    )
    matches = []
    for k, submap in enumerate(submaps):
        points = np.ascontiguousarray(submap.points, dtype=np.float64)
        for found in closures.get_closures(k, points):
            if found.number_of_inliers < config.place_min_inliers:
                continue
            # MapClosures' pose maps the reference map's points into the query map's frame
            reference, query = submaps[found.source_id], submaps[found.target_id]
            relative = np.linalg.inv(np.asarray(found.pose, dtype=np.float64))
            matches.append(
                PlaceMatch(reference.anchor, query.anchor, relative, int(found.number_of_inliers))
            )
    return matches
