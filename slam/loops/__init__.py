"""Loop closures between submaps: candidates, verification against aliasing, factors, consistency, place recognition."""
