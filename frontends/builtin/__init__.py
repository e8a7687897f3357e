"""The filters that ship with solarslam."""

from frontends.builtin.dbscan import Dbscan
from frontends.builtin.labels import SimulatorLabels
from frontends.builtin.panel_pole import PanelPole
from frontends.builtin.patchwork import Patchwork
from frontends.builtin.ransac_ground import RansacGround
from frontends.builtin.simple import (
    Crop,
    MinHeight,
    NoFilter,
    RandomSample,
    StatisticalOutlier,
    Voxel,
)

BUILTIN_FILTERS = (
    NoFilter,
    Crop,
    MinHeight,
    RansacGround,
    PanelPole,
    Dbscan,
    Voxel,
    RandomSample,
    StatisticalOutlier,
    Patchwork,
    SimulatorLabels,
)
