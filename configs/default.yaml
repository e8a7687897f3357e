# solarslam default configuration. Every key is optional; unknown keys are rejected and named.
input:
  scan_topic: null        # PointCloud2 or LaserScan; null = the single one in the bag
  imu_topic: null         # sensor_msgs/Imu; null = the single one, if any
  gnss_topic: null        # sensor_msgs/NavSatFix; null = the single one, if any
  time_field: null        # e.g. {name: t, scale: 1.0e-9, absolute: false}; null = detect
  stamp_marks: start      # which instant of the sweep header.stamp marks: start | end
  sweep_period: 0.1       # s, used when a cloud has no per-point time
  reorder_window: 1.0     # s: longest a record is held to sort by header stamp across topics
  reorder_jitter: 0.05    # s: how far out of stamp order one topic may be recorded
  kitti_azimuth_time: true
