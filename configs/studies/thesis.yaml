# The thesis study on the simulator: no filter, minimum height, RANSAC ground and RANSAC
# panel-and-pole, on a 130 m row in low and in high vegetation, without GNSS and with GNSS only
# at the row ends (outside the rows' polygon).
#   slam compare configs/studies/thesis.yaml --out studies/thesis/      # about 25 min on 2 cores
name: thesis filters
description: The thesis' four pre-filters on a low and a high vegetation row, without GNSS and with GNSS at the row ends.
bags:
  - {name: row_low, simulate: ../simulator/row_low.yaml}
  - {name: row_high, simulate: ../simulator/row_high.yaml}
filters: [none, min_height, ransac_ground, panel_pole]
gnss:
  - none
  - {name: row_ends, outside: rows}
