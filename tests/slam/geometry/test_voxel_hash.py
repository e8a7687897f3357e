"""The growing voxel set: a cloud built chunk by chunk keeps exactly the points one pass over
the whole cloud would keep, through every growth of its table."""

from __future__ import annotations

import numpy as np

from slam.geometry.voxel_hash import VoxelSet, first_in_voxel


def test_chunks_keep_the_first_point_of_each_voxel_of_the_whole() -> None:
    rng = np.random.default_rng(3)
    chunks = [rng.uniform(-20, 20, (n, 3)) for n in (10, 5000, 3, 20000, 700, 20000)]
    voxels = VoxelSet(0.5, capacity=4)  # grows several times
    offset, kept = 0, []
    for chunk in chunks:
        kept.append(voxels.add(chunk) + offset)
        offset += chunk.shape[0]
    whole = np.concatenate(chunks)
    assert np.array_equal(np.concatenate(kept), first_in_voxel(whole, 0.5))
    assert voxels.count == len(np.unique(np.floor(whole / 0.5), axis=0))
    assert voxels.add(whole).size == 0  # every voxel seen: nothing new
