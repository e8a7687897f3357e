# Two corridors joined by a U-turn, back along the headland and past the start: loop closures are
# possible, and aliasing between identical rows is a real danger.
simulator:
  seed: 0
  vegetation: {level: high}
  park: {row_length: 60}
  drive: {scenario: serpentine, corridors: 2, corridor: 2}
