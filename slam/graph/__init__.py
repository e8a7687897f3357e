"""The pose graph, its solve, its robust kernels, the submaps on its nodes and the placement of
the map in ENU."""
