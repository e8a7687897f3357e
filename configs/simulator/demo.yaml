# `slam demo`: a short park (40 m rows) in high vegetation, one corridor end to end, so that the
# whole job (simulate, map with GNSS only at the row ends, evaluate) takes a couple of minutes.
simulator:
  seed: 0
  vegetation: {level: high}
  park: {row_length: 40}
  drive: {scenario: row, speed: 0.9, corridor: 2}
