"""The as-built layout of a solar park from its map: panel tables, their poles and the row lines,
fitted to the map's panel and pole points, written as GeoJSON and drawn over the map."""
