# The thesis case: one 130 m corridor, ankle-high grass, GNSS degrading between the rows.
simulator:
  seed: 0
  vegetation: {level: low}
  drive: {scenario: row, speed: 0.9, corridor: 2}
