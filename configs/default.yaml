# solarslam default configuration. Every key is optional; unknown keys are rejected and named.
# Each section's top keys are the ones a user sets for a new vehicle or recording; its `advanced:`
# block holds the tuning knobs (docs/configuration.md says what each does and when to change it).
# `slam run` writes the effective config (these defaults plus your changes) next to every result.
input:
  scan_topic: null  # PointCloud2 or LaserScan topic
  imu_topic: null  # sensor_msgs/Imu topic
  gnss_topic: null  # sensor_msgs/NavSatFix topic
  time_field: null  # override the detected per-point time field
  stamp_marks: start  # which instant of the sweep header.stamp marks
  stamp_source: header  # what stamps each message of a bag: its header.stamp, or the bag's record time (for a driver whose header stamps go backwards or repeat; a sweep then ends at its record time, and each topic is as late as it was recorded)
  imu_rotation: [0.0, 0.0, 0.0, 1.0]  # IMU frame to LiDAR frame rotation, quaternion x, y, z, w
  max_scans: null  # stop after this many scans (a quick look at a long bag)
  advanced:
    intensity_field: null  # PointCloud2 field used as intensity; null = reflectivity, intensity, reflectance or i, the first present
    sweep_period: 0.1  # sweep duration (s) when the cloud has no time field; with one, what tells its unit (a sweep's times span about this long)
    reorder_window: 1.0  # s: the longest a record is held to put header stamps in order across topics
    reorder_jitter: 0.05  # s: how far out of stamp order one topic's own messages may be recorded
    gravity_window: 0.5  # s of accelerometer readings averaged to measure gravity: its direction for each scan, its magnitude before the first (unless imu.advanced.gravity)
    kitti_azimuth_time: true  # KITTI: derive per-point time from the azimuth of the sweep
odometry:
  min_range: 1.5  # m: closer returns are dropped (the mower itself)
  max_range: 80.0  # m: farther returns are dropped
  deskew: true  # motion-compensate with per-point times
  advanced:
    min_points: 100  # fewer points after the pre-filters, or within min_range .. max_range, and a scan is not registered (too few to match: its pose follows the motion)
    voxel_size: 2.0  # m: KISS-ICP map voxel (coarse: the Gaussian refinement is the precise stage); null = max_range / 100
    max_points_per_voxel: 20
    initial_threshold: 0.5  # m: correspondence threshold before motion is known
    min_motion: 0.01  # m per scan below which the threshold is not adapted (a mower is slow)
    threads: 0  # registration threads; 0 = all cores
    refine: true  # refine each KISS-ICP pose against a map of voxel Gaussians
    refine_voxel: 0.5  # m: Gaussian map voxel
    refine_sample: 0.25  # m: spacing of the scan points used to refine
    refine_points: 8000  # most scan points used to refine (4x that to map)
    refine_map_sample: 0.15  # m: spacing of the scan points added to the map
    refine_kernel: 3.0  # Cauchy kernel width, in voxel standard deviations
    refine_iterations: 12  # Gauss-Newton steps per scan
    motion_prior_translation: 0.005  # m: the refinement is held to the predicted pose with this sigma per step (a mower's speed changes by millimetres in 0.1 s), so a direction the scan does not constrain (an open field with the ground filtered out) keeps the motion instead of sliding by decimetres; null = no prior
    motion_prior_rotation: 0.0025  # rad: idem, for the rotation
    motion_prior_lateral: null  # m: idem, sideways and up, where the vehicle is held to its wheels (nonholonomic); never looser than motion_prior_translation; null = that. Opt-in: 0.001 halves the per-second error in swaying high vegetation, but the position then follows the heading's errors and several filter presets drift further (scripts/bench_run.py)
    jump_sigmas: 40.0  # motion-prior sigmas KISS-ICP's step may leave the prediction by before the prediction replaces it (0.2 m and 0.1 rad by default: a mower's speed changes by a centimetre a scan, its turn rate by milliradians)
    refine_radius: 60.0  # m: Gaussian map voxels kept around the sensor
    sigma_translation: 0.002  # m: odometry step noise floor, per axis
    sigma_translation_per_m: 0.005  # added translation noise per metre of the step
    sigma_rotation: 0.00015  # rad: odometry step rotation noise floor, per axis
    sigma_rotation_per_rad: 0.01  # added rotation noise per radian of the step
    imu_prediction: true  # with an IMU, its motion since the last scan is the registration's initial guess, deskew motion and motion prior (else, and without an IMU, constant velocity)
    nonholonomic: true  # a wheeled vehicle: the predicted motion (guess, deskew, motion prior) moves only along its forward axis, never sideways or up, so that a sideways slip the scan does not see (along a row's panel planes) is not carried into the next scan
    forward_axis: null  # the vehicle's forward axis in the LiDAR frame (either sign); null = the principal direction of the registered steps
    wheel_origin: null  # m: the point the vehicle turns and tilts about (between the rear wheels, on the ground) in the LiDAR frame: a sensor ahead of it swings sideways in a turn, one on a mast in a bump, and the predicted motion does too; null = the sensor itself
    degeneracy_threshold: 3.5e-05  # whitened Hessian eigenvalue per refined point below which a direction counts as degenerate and its odometry weight is scaled by eigenvalue/threshold (per point, so that refine_points does not change it; 3.5e-5 is a whitened eigenvalue of 0.2 over the ~5,800 points a simulated row's refinement uses; those rows give 4e-5 to 6e-3)
    degeneracy_min_weight: 0.01  # the least weight a degenerate direction keeps
submaps:
  advanced:
    distance: 10.0  # m travelled per submap
    voxel_size: 0.1  # m: submap point downsampling
graph:
  optimizer: lm  # batch Levenberg-Marquardt at the end, or iSAM2 incrementally
  advanced:
    max_iterations: 100
    prior_sigma_translation: 0.001  # m: the first pose's prior without GNSS (start known)
    prior_sigma_rotation: 0.0001  # rad, idem
    gnss_prior_sigma_translation: 10.0  # m: the first pose's prior when GNSS places the map
    gnss_prior_sigma_yaw: 0.5  # rad: idem, about the vertical
    gnss_prior_sigma_tilt: 0.01  # rad: idem, roll and pitch (from gravity or the start)
gnss:
  enabled: true  # use GNSS fixes when the input has them
  origin: null  # ENU origin lat, lon, alt; null = the first good fix that agrees with the others
  lever_arm: null  # m: antenna in the LiDAR frame; null = from a simulator's meta.json, else 0
  min_status: 0  # lowest NavSatStatus used: 0 fix, 1 SBAS, 2 GBAS/RTK
  max_std: 0.1  # m: fixes with a larger horizontal std are rejected (RTK float reports ~0.15 m but is often off by half a metre, and slowly)
  max_speed: 40.0  # m/s: a fix farther from the majority of the fixes than this speed reaches (plus speed_sigmas of their std) is rejected as unreachable; a mower may set 5
  dropout: []  # outage specs, e.g. time:30-90, region:rows.geojson
  advanced:
    correlation_time: 1.0  # s: fixes closer than this share their error; their variance is inflated so that together they weigh as one
    speed_sigmas: 3.0  # slack of the speed gate in standard deviations of the two fixes' positions
    default_std: 1.0  # m: std used when a fix reports no covariance
    min_std: 0.005  # m: floor on the reported std (receivers are optimistic)
    kernel: cauchy
    kernel_width: 2.0  # robust kernel width in standard deviations
    heading_distance: 10.0  # m of good fixes that set the map-to-ENU yaw
    snap_time: 0.001  # s: a fix this close to a scan is put on that node
    max_gap: 0.5  # s: a fix farther than this from any scan is rejected
imu:
  enabled: false  # IMU factors in the graph (opt-in: where the odometry's rotation errs for a moment in a fast turn, its positions already compensate, and the IMU's correct rotation then bends them; measured in scripts/bench_run.py)
  translation: null  # m: IMU origin in the LiDAR frame; null = a simulator's meta.json imu_offset, else 0 (the rotation is input.imu_rotation)
  advanced:
    keyframe_interval: 1.0  # s between the nodes that carry velocity and bias (an IMU factor spans one interval: long enough that the odometry's jitter is small against the motion)
    gyro_noise: 0.0005  # rad/s/sqrt(Hz): gyro white noise (ICM-20948: 2.6e-4, doubled)
    accel_noise: 0.005  # m/s^2/sqrt(Hz): accelerometer white noise (ICM-20948: 2.3e-3, doubled)
    gyro_bias_walk: 2.0e-05  # rad/s^2/sqrt(Hz): random walk of the gyro bias
    accel_bias_walk: 0.0005  # m/s^3/sqrt(Hz): random walk of the accelerometer bias
    integration_sigma: 0.0001  # m/s/sqrt(Hz): noise of integrating velocity into position (keeps the preintegrated covariance well conditioned)
    gyro_bias_sigma: 0.05  # rad/s: prior on the first gyro bias (a MEMS gyro's turn-on offset is a few deg/s; the LiDAR's rotations pin it down)
    accel_bias_sigma: 0.2  # m/s^2: prior on the first accelerometer bias (a MEMS part's offset is tens of mg)
    velocity_sigma: 0.1  # m/s: prior on the first node's velocity, per axis (its value comes from finite differences of the odometry)
    gravity: null  # m/s^2: local gravity; null = measured from the accelerometer at the start, which also absorbs its vertical bias and scale error
loops:
  enabled: true  # search for loop closures between submaps
  place_recognition: false  # also take candidates from MapClosures' density-map features, wherever the estimate puts them (needs pip install 'solarslam[map_closures]'; verified like the rest)
  advanced:
    min_time_gap: 30.0  # s between the two anchors (not the same pass)
    min_distance_gap: 30.0  # m travelled between the two anchors (not neighbours)
    search_radius: 8.0  # m: anchors this far apart horizontally, plus the gate
    uncertainty_scale: 2.0  # multiplier on the graph's relative sigmas for the search and the gate (the odometry sigmas are calibrated on straight rows; turns and fast drives drift more)
    gate: 3.0  # sigmas of the relative uncertainty searched and accepted (the verification gate is chi-square on yaw and translation, at the probability of +-gate sigmas in 1-D)
    place_density_resolution: 0.5  # m: cell of MapClosures' bird's-eye density image
    place_density_threshold: 0.05  # density below which a cell counts as empty
    place_hamming_threshold: 50  # largest Hamming distance of matched ORB features
    place_min_inliers: 5  # RANSAC inliers a MapClosures match needs to be a candidate
    max_candidates: 3  # target submaps tried per query submap, nearest first
    target_voxel: 0.25  # m: target downsampling
    query_voxel: 0.4  # m: query downsampling
    max_query_points: 4000  # query points registered (a random subset beyond)
    iterations: 30  # ICP iterations per stage
    inlier_distance: 0.3  # m: a registered query point this close lies on the target
    overlap_distance: 2.0  # m: a query point this close to any target point is in the shared region
    ground_height: 0.3  # m above the lowest point of its 2 m cell: ground, registered but not scored (it fits at any shift, so it would hide which row matched)
    min_overlap: 0.3  # fraction of query points in the shared region
    min_fitness: 0.6  # fraction of the shared, non-ground query points within inlier_distance
    max_rmse: 0.1  # m: RMS point-to-plane distance of the inliers
    ambiguity_ratio: 0.9  # a distinct solution inside the gate scoring this fraction of the best's fitness makes the closure ambiguous
    distinct_distance: 1.0  # m: solutions farther apart than this are distinct
    hypothesis_spacing: 1.5  # m: grid of horizontal starting offsets inside the gate (also the first ICP stage's correspondence distance, so that the grid's cells are covered)
    max_hypotheses: 25  # starting offsets tried, the most likely first
    sigma_rotation: 0.01  # rad: closure factor, per axis
    sigma_translation: 0.1  # m: idem
    degenerate_ratio: 0.05  # a direction whose registration information (whitened by the sigmas) is below this fraction of the firmest direction's is loosened in proportion (along a row)
    min_weight: 0.001  # the least weight a loosened direction keeps
    consistency_probability: 0.999  # a closure whose residual on the solution with every closure fails the chi-square test (6 axes, its own information) at this probability is dropped, the worst first, and the graph solved again (1: none is dropped)
    kernel: cauchy  # robust kernel of the closure factor
    kernel_width: 2.0  # robust kernel width in standard deviations
output:
  map_voxel_size: 0.1  # m: map.ply downsampling
  plots: true  # write map_topdown.png
  advanced:
    topdown_cell: 0.1  # m: map_topdown.png cell
