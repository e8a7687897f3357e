"""The mapper's map outputs: the downsampled cloud (`map.ply`), its description (`map.json`) and the
picture from above (`map_topdown.png`)."""

from slam.outputs.map_json import write_map_json
from slam.outputs.ply import read_map_ply, write_map_ply
from slam.outputs.topdown import render_topdown
from slam.outputs.voxel import voxel_downsample

__all__ = ["read_map_ply", "render_topdown", "voxel_downsample", "write_map_json", "write_map_ply"]
