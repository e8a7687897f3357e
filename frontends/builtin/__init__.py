"""The filters that ship with solarslam."""

from frontends.builtin.panel_pole import PanelPole
from frontends.builtin.ransac_ground import RansacGround
from frontends.builtin.simple import Crop, MinHeight, NoFilter, StatisticalOutlier, Voxel

BUILTIN_FILTERS = (NoFilter, Crop, MinHeight, RansacGround, PanelPole, Voxel, StatisticalOutlier)
