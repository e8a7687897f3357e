# solarslam default configuration. Every key is optional; unknown keys are rejected and named.
# `slam run` writes the effective config (these defaults plus your changes) next to every result.
input:
  scan_topic: null  # PointCloud2 or LaserScan topic
  imu_topic: null  # sensor_msgs/Imu topic
  gnss_topic: null  # sensor_msgs/NavSatFix topic
  time_field: null  # override the detected per-point time field
  intensity_field: null  # PointCloud2 field used as intensity; null = reflectivity, intensity, reflectance or i, the first present
  stamp_marks: start  # which instant of the sweep header.stamp marks
  sweep_period: 0.1  # sweep duration (s) when the cloud has no time field
  reorder_window: 1.0  # s: the longest a record is held to put header stamps in order across topics
  reorder_jitter: 0.05  # s: how far out of stamp order one topic's own messages may be recorded
  imu_rotation: [0.0, 0.0, 0.0, 1.0]  # IMU frame to LiDAR frame rotation, quaternion x, y, z, w
  gravity_window: 0.5  # s of accelerometer readings averaged for a scan's gravity
  max_scans: null  # stop after this many scans (a quick look at a long bag)
  kitti_azimuth_time: true  # KITTI: derive per-point time from the azimuth of the sweep
odometry:
  min_range: 1.5  # m: closer returns are dropped (the mower itself)
  max_range: 80.0  # m: farther returns are dropped
  voxel_size: 2.0  # m: KISS-ICP map voxel (coarse: the Gaussian refinement is the precise stage); null = max_range / 100
  max_points_per_voxel: 20
  initial_threshold: 0.5  # m: correspondence threshold before motion is known
  min_motion: 0.01  # m per scan below which the threshold is not adapted (a mower is slow)
  deskew: true  # motion-compensate with per-point times
  threads: 0  # registration threads; 0 = all cores
  refine: true  # refine each KISS-ICP pose against a map of voxel Gaussians
  refine_voxel: 0.5  # m: Gaussian map voxel
  refine_sample: 0.25  # m: spacing of the scan points used to refine
  refine_points: 8000  # most scan points used to refine (4x that to map)
  refine_map_sample: 0.15  # m: spacing of the scan points added to the map
  refine_kernel: 3.0  # Cauchy kernel width, in voxel standard deviations
  refine_iterations: 12  # Gauss-Newton steps per scan
  refine_radius: 60.0  # m: Gaussian map voxels kept around the sensor
  sigma_translation: 0.002  # m: odometry step noise floor, per axis
  sigma_translation_per_m: 0.005  # added translation noise per metre of the step
  sigma_rotation: 0.00015  # rad: odometry step rotation noise floor, per axis
  sigma_rotation_per_rad: 0.01  # added rotation noise per radian of the step
submaps:
  distance: 10.0  # m travelled per submap
  voxel_size: 0.1  # m: submap point downsampling
graph:
  optimizer: lm  # batch Levenberg-Marquardt at the end, or iSAM2 incrementally
  max_iterations: 100
  prior_sigma_translation: 0.001  # m: the first pose's prior without GNSS (start known)
  prior_sigma_rotation: 0.0001  # rad, idem
  gnss_prior_sigma_translation: 10.0  # m: the first pose's prior when GNSS places the map
  gnss_prior_sigma_yaw: 0.5  # rad: idem, about the vertical
  gnss_prior_sigma_tilt: 0.01  # rad: idem, roll and pitch (from gravity or the start)
gnss:
  enabled: true  # use GNSS fixes when the input has them
  origin: null  # ENU origin lat, lon, alt; null = the first good fix
  lever_arm: null  # m: antenna in the LiDAR frame; null = from a simulator's meta.json, else 0
  min_status: 0  # lowest NavSatStatus used: 0 fix, 1 SBAS, 2 GBAS/RTK
  max_std: 0.1  # m: fixes with a larger horizontal std are rejected (RTK float reports ~0.15 m but is often off by half a metre, and slowly)
  correlation_time: 1.0  # s: fixes closer than this share their error; their variance is inflated so that together they weigh as one
  default_std: 1.0  # m: std used when a fix reports no covariance
  min_std: 0.005  # m: floor on the reported std (receivers are optimistic)
  kernel: cauchy
  kernel_width: 2.0  # robust kernel width in standard deviations
  heading_distance: 10.0  # m of good fixes that set the map-to-ENU yaw
  snap_time: 0.001  # s: a fix this close to a scan is put on that node
  max_gap: 0.5  # s: a fix farther than this from any scan is rejected
  dropout: []  # outage specs, e.g. time:30-90, region:rows.geojson
output:
  map_voxel_size: 0.1  # m: map.ply downsampling
  topdown_cell: 0.1  # m: map_topdown.png cell
  plots: true  # write map_topdown.png
