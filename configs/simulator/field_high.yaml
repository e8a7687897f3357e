# A field drive: a hillside (6% along the rows, 4% across), a mower shaking on rough ground and
# spinning in place at the row ends, through three corridors and back over the start, in
# vegetation up to about 1.2 m. Rows of two tables keep the drive to about four minutes.
simulator:
  seed: 0
  vegetation: {level: high}
  ground: {terrain: hillside}
  park: {row_length: 26}
  drive: {scenario: serpentine, corridors: 3, corridor: 2, turn: spot, vibration: 0.015}
  # mounted as on a real mower, published on /tf_static as the drivers publish it
  imu: {rotation: [0.0, 0.0, 180.0]}  # roll, pitch, yaw in degrees: IMU frame to LiDAR frame
  gnss: {lever_arm: [-0.3, 0.0, 0.6]}  # m: the antenna on a mast
  tf_static: true
