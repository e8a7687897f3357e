# The field drive of field_high.yaml in ankle-high grass: a hillside, a shaking mower spinning in
# place at the row ends, three corridors and back over the start.
simulator:
  seed: 0
  vegetation: {level: low}
  ground: {terrain: hillside}
  park: {row_length: 26}
  drive: {scenario: serpentine, corridors: 3, corridor: 2, turn: spot, vibration: 0.015}
  # mounted as on a real mower, published on /tf_static as the drivers publish it
  imu: {rotation: [0.0, 0.0, 180.0]}  # roll, pitch, yaw in degrees: IMU frame to LiDAR frame
  gnss: {lever_arm: [-0.3, 0.0, 0.6]}  # m: the antenna on a mast
  tf_static: true
