# The sensors mounted as on a real mower: the IMU inside the Ouster housing, its frame turned 180°
# about z from the LiDAR frame; the GNSS antenna on a mast behind and above the LiDAR; the IMU's
# stamps 15 ms late. The mounting is published on /tf_static (base_link, os_sensor, os_imu,
# os_lidar, gnss), as the Ouster and GNSS drivers publish it; meta.json holds the true values.
simulator:
  seed: 0
  vegetation: {level: high}
  imu:
    rotation: [0.0, 0.0, 180.0]  # roll, pitch, yaw in degrees: IMU frame to LiDAR frame
    offset: [0.006, -0.012, 0.008]  # m, in the LiDAR frame
    time_offset: 0.015  # s: a sample taken at t is stamped t + 0.015
  gnss:
    lever_arm: [-0.3, 0.0, 0.6]  # m: the antenna on a mast, in the LiDAR frame
  tf_static: true
