# The same corridor in vegetation up to about 1.2 m, which hides the ground and the poles' feet.
simulator:
  seed: 0
  vegetation: {level: high}
  drive: {scenario: row, speed: 0.9, corridor: 2}
