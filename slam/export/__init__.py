"""GIS exports of a run's map: a classified, georeferenced LAZ and GeoTIFF rasters."""
