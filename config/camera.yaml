# cairn camera pipeline: the settings of the visual EKF-SLAM that `cairn-slam` runs on camera recordings (KITTI,
# EuRoC, VAMR, the cairn-sim rover drives). One file for every recording: nothing here describes a lens, a camera
# mounting or a vehicle. What differs between recordings is calibration (intrinsics, distortion, T_body_camera)
# and lives in the recording (recording.yaml `cameras.camera0`, docs/recording-format.md). Every key is
# documented in docs/configuration.md ("Camera settings"); unknown keys are errors. `--config FILE` gives another
# file, `--set SECTION.KEY=VALUE` one value.
format: cairn-camera-config
version: 1

features:
  # FAST + ORB features per image, bucketed on a grid of cells with at most cell_cap each. Chosen default, the
  # settings of the cairn-sim rover recordings (rover_slam_replay); fsw/vision/README.md's tuning study measured
  # neighbouring settings on KITTI 07 (0.6-9 % ATE), so these were kept, not fitted.
  max_features: 400
  grid_cols: 16
  grid_rows: 12
  cell_cap: 8

filter:
  # EKF states. 1200 holds the 500-state map budget with room for rigid bodies; max_state_dim is the map budget
  # (time per update grows with its square): least recently seen landmarks out of view are evicted past it.
  # Chosen defaults (fsw/slam RoverSlamConfig, the rover recordings).
  state_capacity: 1200
  max_state_dim: 500
  # Prior variances of the start: the pose is given (the ground truth's first pose), 1e-6 (σ 1 mm / 1e-3 on the
  # quaternion); velocity and angular rate 1e-2 (σ 0.1 m/s, 0.1 rad/s); the rover model's gyro bias 2.5e-5
  # (σ 5 mrad/s, a MEMS gyro after its start-up calibration). Priors, not fitted.
  initial_pose_variance: 1.0e-6
  initial_rate_variance: 1.0e-2
  initial_gyro_bias_variance: 2.5e-5
  # 1: the plain EKF update. The iterated update was measured and not kept (docs/consistency.md).
  update_iterations: 1
  # Inverse-depth points confidently behind their anchor (ρ + 3σ_ρ < 0) are removed and re-initialised from
  # their next ray (fsw/estimation README "The mirrored branch"; measured better on the paper simulation and
  # KITTI 07).
  remove_mirrored: true
  # Delayed use of inverse-depth points: 0 uses every sighting from the first (undelayed); R > 0 holds a new point
  # until the two-view triangulation of its first ray and the current sighting gives σ_ρ ≤ R·max(ρ, ρ0), then
  # linearises that update at the triangulated ρ (docs/consistency.md, "Delayed use").
  release_sigma_ratio: 0.0

depth_prior:
  # A new inverse-depth point starts at ρ0 ± σ_ρ along its ray (Civera, Davison and Montiel 2008). from_map:
  # once min_map_points point landmarks are in view, ρ0 is the median of their inverse distances from the camera
  # and σ_ρ the larger of their spread (1.4826 × MAD) and ρ0/2, so that infinity stays inside 2σ as in Civera's
  # prior (fsw/slam depth_prior.hpp). Off: measured on all rows against the fixed prior
  # (docs/rover-slam-results.md, "Frame step and reverse") it improves KITTI step 1 from frames 0, 1, 2, step 3,
  # reversed and VAMR, but makes step 2 and KITTI after a map rebuild worse and leaves EuRoC 0.4 mm over its
  # drift bound without --rho0. min_map_points 8: chosen (a median of fewer is one or two points), not fitted.
  # ρ0 0.1 1/m (10 m) ± 0.5 (the rover recordings' values) is every point's prior when off, and the first
  # map's when on; the first map sets the monocular scale.
  rho0_inv_m: 0.1
  sigma_rho_inv_m: 0.5
  from_map: false
  min_map_points: 8

measurement:
  # σ of a feature's pixel position: sub-pixel FAST corners; chosen default (fsw/slam RoverSlamConfig).
  pixel_sigma_px: 1.0

association:
  # χ²(2) 99 % gate on the predicted pixel; ORB-SLAM's tracking cap of 50 of 256 bits; Lowe's ratio 0.8 (Lowe
  # 2004, Fig. 11). Textbook values; docs/rover-slam-results.md measured others (not better on all rows).
  chi2_gate: 9.21
  max_hamming: 50
  ratio: 0.8
  # true: a feature's distance to a landmark is the smaller of its distances to the landmark's first and its
  # latest matched descriptor. Off: measured (docs/rover-slam-results.md, "Frame step and reverse").
  best_of_recent: false

map_aided:
  # Map in view with wheel odometry or a gyro (fsw/slam RoverSlamConfig defaults, the Mars-yard rover).
  target_in_view: 60
  max_new_per_frame: 12
  max_point_updates: 50

map_camera_only:
  # A camera alone (constant velocity): every frame is only as good as its matches, so a denser map in view.
  # Measured on KITTI 07 (tools/slam/README.md): the rover's 60 / 12 / 50 lost the scale there (ATE 7 %).
  target_in_view: 120
  max_new_per_frame: 25
  max_point_updates: 80

camera_only:
  # The paper's constant-velocity model (§6.2): velocity and rate random walks per √s. Nothing is known of the
  # start velocity: 0 ± 1 m/s. Chosen for a road vehicle or a hand-held camera alike; the neighbouring values
  # measured on KITTI (docs/rover-slam-results.md) were not better on all rows.
  sigma_v_mps_per_sqrt_s: 2.0
  sigma_omega_radps_per_sqrt_s: 0.2
  start_velocity_sigma_mps: 1.0

gyro_only:
  # A gyro without wheels (EuRoC's IMU as GYRO_RATES): position by a velocity random walk of this σ per √s
  # (fsw/estimation RoverNoise's default); the gyro bias is unknown (EuRoC's ADIS16448 starts with biases up
  # to 0.08 rad/s), so its prior σ is 0.1 rad/s and the images learn it.
  speed_sigma_mps_per_sqrt_s: 0.3
  bias_sigma_radps: 0.1
