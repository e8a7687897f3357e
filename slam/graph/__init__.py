"""The pose graph, its solve, the submaps on its nodes and the placement of the map in ENU."""
