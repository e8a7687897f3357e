# solarslam configuration: the keys a user sets for a new vehicle or recording, at their defaults.
# Every key is optional; unknown keys are rejected and named. Each section also has an `advanced:`
# block of tuning knobs, described in docs/configuration.md with when to change them; every run
# writes its effective config.yaml (these defaults, the advanced blocks and your changes) beside
# its results.
input:
  scan_topic: null  # PointCloud2 or LaserScan topic
  imu_topic: null  # sensor_msgs/Imu topic
  gnss_topic: null  # sensor_msgs/NavSatFix topic
  time_field: null  # override the detected per-point time field
  stamp_marks: start  # which instant of the sweep header.stamp marks
  stamp_source: header  # what stamps each message of a bag: its header.stamp, or the bag's record time (for a driver whose header stamps go backwards or repeat; a sweep then ends at its record time, and each topic is as late as it was recorded)
  imu_rotation: null  # IMU frame to LiDAR frame rotation, quaternion x, y, z, w; null = the bag's /tf_static, a simulator's meta.json, else aligned (identity)
  max_scans: null  # stop after this many scans (a quick look at a long bag)
odometry:
  min_range: 1.5  # m: closer returns are dropped (the mower itself)
  max_range: 80.0  # m: farther returns are dropped
  deskew: true  # motion-compensate with per-point times
graph:
  optimizer: lm  # batch Levenberg-Marquardt at the end, or iSAM2 incrementally
gnss:
  enabled: true  # use GNSS fixes when the input has them
  origin: null  # ENU origin lat, lon, alt; null = the first good fix that agrees with the others
  lever_arm: null  # m: antenna in the LiDAR frame; null = the bag's /tf_static, a simulator's meta.json, else 0
  min_status: 0  # lowest NavSatStatus used: 0 fix, 1 SBAS, 2 GBAS/RTK
  max_std: 0.1  # m: fixes with a larger horizontal std are rejected (RTK float reports ~0.15 m but is often off by half a metre, and slowly)
  max_speed: 40.0  # m/s: a fix farther from the majority of the fixes than this speed reaches (plus advanced.speed_sigmas of their std) is rejected as unreachable; a mower may set 5
  dropout: []  # outage specs, e.g. time:30-90, region:rows.geojson
imu:
  enabled: false  # IMU factors in the graph (opt-in: where the odometry's rotation errs for a moment in a fast turn, its positions already compensate, and the IMU's correct rotation then bends them; measured in scripts/bench_run.py)
  translation: null  # m: IMU origin in the LiDAR frame; null = the bag's /tf_static, a simulator's meta.json imu_offset, else 0 (the rotation is input.imu_rotation)
loops:
  enabled: true  # search for loop closures between submaps
  place_recognition: false  # also take candidates from MapClosures' density-map features, wherever the estimate puts them (needs pip install 'solarslam[map_closures]'; verified like the rest)
output:
  map_voxel_size: 0.1  # m: map.ply downsampling
  plots: true  # write map_topdown.png
  export: false  # write export/: map.laz and GeoTIFF rasters for GIS tools
