# The field drive of field_high.yaml in ankle-high grass: a hillside, a shaking mower spinning in
# place at the row ends, three corridors and back over the start.
simulator:
  seed: 0
  vegetation: {level: low}
  ground: {terrain: hillside}
  park: {row_length: 26}
  drive: {scenario: serpentine, corridors: 3, corridor: 2, turn: spot, vibration: 0.015}
