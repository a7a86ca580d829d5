# cairn default rover: the configuration cairn-fsw flies with, and the one the rover simulator (cairn-sim rover)
# uses for its geometry and sensors. Every key is documented in docs/configuration.md; unknown keys are errors.
# Paths are relative to this file.
format: cairn-fsw-config
version: 1

rover:
  wheel_radius_m: 0.15          # the simulator uses exactly these three
  track_width_m: 0.60
  ticks_per_revolution: 4096
  wheel_timeout_ms: 50          # 5 missed WHEEL_ENCODERS frames (100 Hz): fall back to gyro-only propagation
  speed_sigma_mps: 0.02         # encoder forward-speed noise
  lateral_sigma_mps: 0.02       # non-holonomic slack: lateral and vertical speed noise
  wheel_yaw_rate_sigma_radps: 0.05
  fallback_speed_sigma: 0.3     # m/s per sqrt(s): velocity random walk while the wheels are silent
  slip_threshold_radps: 0.15    # |wheel yaw rate - gyro yaw rate| above which the wheels slip
  slip_inflation: 5.0
  # No wheel and no gyro sample at all (a silent bus): keep the last velocity this long, with a velocity random
  # walk, then hold the pose with a growing position covariance (rover_motion_model.hpp).
  silence_propagation_ms: 2000
  silence_speed_sigma: 0.1      # m/s per sqrt(s): a driving rover keeps its speed over a short silence
  silence_hold_sigma_m: 0.3     # m per sqrt(s) while the pose is held
  silence_hold_speed_sigma_mps: 0.5

gyro:
  enabled: true
  scale: 1.0                    # multiplies the decoded rate
  # R_body_sensor, row-major: body rate = scale * R * sensor rate. The rover's IMU is mounted axis-aligned.
  body_from_sensor: [1, 0, 0,
                     0, 1, 0,
                     0, 0, 1]
  noise_density: 1.7e-4         # rad/s/sqrt(Hz)
  bias_random_walk: 2.0e-5      # rad/s^2/sqrt(Hz)
  timeout_ms: 25                # 5 missed GYRO_RATES frames (200 Hz)

accelerometer:
  enabled: false                # the estimator runs without it; frames are decoded and counted only

can:
  interface: can0               # SocketCAN interface (a replay reads every interface of its can.log)
  dbc: rover.dbc
  # The DBC messages the flight program keeps: a vehicle DBC may hold hundreds more, which are read and dropped.
  messages: [GYRO_RATES, ACCELERATION, WHEEL_ENCODERS, BODY_VELOCITY, ACKERMANN]
  bitrate_note: "500 kbit/s classic CAN, set on the interface (ip link set can0 type can bitrate 500000)"
  max_frames_per_cycle: 16      # frames read per CAN task run (bounded work, sized with can_rx's budget below):
                                # the default drive sends 500 frames/s (5 per 10 ms), so a backlog drains at 11/frame
  fusion_horizon_ms: 60         # the estimator runs this far behind the clock so late samples still land in order

camera:
  driver: v4l2                  # v4l2 | aravis | replay (--replay forces replay)
  device: /dev/video0           # v4l2: the device node; aravis: the camera id ("" = first found)
  width: 640
  height: 480
  rate_hz: 15
  pixel_format: mono8           # mono8 | mono16 | yuyv (v4l2); mono8 | mono16 (aravis)
  pool_slots: 4
  lens:
    model: pinhole              # pinhole | equidistant | omni
    intrinsics: [400, 400, 319.5, 239.5]   # fx, fy, cx, cy [px]
    distortion_model: none      # none | radtan (k1, k2, p1, p2[, k3]) | equidistant (k1..k4) (omni: radtan + xi) | radial-pixel (k1, k2 on pixel offsets)
    distortion: []
  # Maps camera coordinates (z forward, x right, y down) into the body frame: 0.30 m ahead, 0.85 m up, pitched
  # 20 degrees down. Row-major 4x4.
  T_body_camera: [ 0.0, -0.3420201,  0.9396926, 0.30,
                  -1.0,  0.0,        0.0,       0.00,
                   0.0, -0.9396926, -0.3420201, 0.85,
                   0.0,  0.0,        0.0,       1.00]

features:
  levels: 4
  fast_threshold: 20
  fast_threshold_low: 12
  grid_cols: 16
  grid_rows: 12
  cell_cap: 8
  max_features: 400
  subpixel: true
  simd: auto                    # widest vector kernels this CPU runs, or scalar (front end and relocalisation); the same results either way

estimator:
  vision_enabled: true          # false (or --dead-reckoning): odometry only, frames counted and dropped
  state_capacity: 1200          # states the covariance is sized for (16 robot + landmarks)
  max_state_dim: 500            # map budget: the least recently seen landmarks are evicted above it (cost ~ n^2)
  max_landmarks: 200
  rigid_bodies: true            # fuse clusters of confirmed points into rigid-body landmarks
  ransac: true                  # 1-point RANSAC over the associations
  pixel_sigma: 1.0              # px, feature measurement noise
  association:
    chi2_gate: 9.21             # 99% of chi2(2)
    max_hamming: 50
    ratio: 0.8
  inverse_depth:
    rho0: 0.1                   # 1/m: initial inverse distance (10 m)
    sigma_rho: 0.5
    linearity_threshold: 0.1
  confirm_hits: 3
  delete_after_misses: 10
  lost:                         # lost mode: matches collapsed (health fault bit 8 while it lasts)
    min_matches: 4              # a frame with fewer accepted measurements is poor
    after_frames: 5             # this many poor frames in a row: lost
    reinitialise: false         # true: a lost SLAM that sees a textured frame again drops the map and rebuilds it
    reinit_min_features: 40     # ... when that frame has at least this many features
    recover_min_matches: 10     # while lost, gated matches count only if there are at least this many
    relocalise: true            # while lost, match every map descriptor (no gates) and find the pose by P3P RANSAC
    relocalisation:
      max_hamming: 40           # descriptor cap without a geometric gate (tracking uses 50)
      ratio: 0.8                # best < ratio x second best over the whole frame
      max_hypotheses: 200       # P3P samples, adaptive below this
      threshold_px: 4.0         # reprojection error of an inlier
      min_inliers: 12           # fewer: not relocalised
      max_depth_ratio: 0.3      # inverse-depth points take part only with sigma_rho / rho below this
  track_before_integrate:       # a new landmark is first followed outside the state (seed 004's delay)
    frames: 0                   # frames it must be followed before it enters the state; 0: off
    search_radius_px: 40
    max_misses: 2
  initial_pose:                 # the start pose of the body in the map: the map origin is on the ground below
    position: [0, 0, 0.15]      # the start (as the simulator's world); the body origin is 0.15 m above it
    quaternion: [1, 0, 0, 0]    # w, x, y, z
  initial_sigma:
    position_m: 0.001
    attitude_rad: 0.001
    velocity_mps: 0.1
    angular_rate_radps: 0.01
    gyro_bias_radps: 0.005

executive:
  minor_frame_ms: 10
  minor_frames_per_major: 100   # 1 s major frame: the heartbeat and health rate
  # A task runs in minor frame m when m % divisor == offset; within a frame in ascending order. Budgets of the
  # tasks of one frame must fit the minor frame. Measured on the development host (wall-speed replay of the
  # simulator's default recording, 640x480, 400 features; `toolchain/run bench replay-realtime`): camera_rx p99
  # 3.2-4.4 ms, max 5.6 ms; estimate p99 1.5-2.4 ms, max 3.1 ms; can_rx p99 0.04 ms, but up to 1.9 ms when it
  # drains a backlog after a stall of the host (~59 us a frame with cold caches), hence 16 frames and 1 ms. The
  # estimate task has the odd frames to itself (with can_rx); the others share the even ones.
  tasks:
    can_rx:    {divisor: 1,   offset: 0, budget_us: 1000, order: 0}
    camera_rx: {divisor: 2,   offset: 0, budget_us: 8000, order: 1}
    estimate:  {divisor: 2,   offset: 1, budget_us: 9000, order: 2}
    telemetry: {divisor: 2,   offset: 0, budget_us: 500,  order: 3}
    health:    {divisor: 100, offset: 2, budget_us: 500,  order: 4}
  # Rate groups (fsw/exec RateGroups): each group on a thread of its own pinned to its core, released by one tick
  # (with --realtime or the real drivers; a fast replay runs them on one thread, in this order, deterministically).
  # The vision front end hands its FeatureFrames to estimate through a lock-free queue. No core: realtime.cpu.
  # A core the machine does not have (or two groups on one core) puts every group on one thread on realtime.cpu.
  groups:
    - {name: vision, core: 2, tasks: [camera_rx]}
    - {name: main,   core: 1, tasks: [can_rx, estimate, telemetry, health]}

telemetry:
  destination: "127.0.0.1:5600" # cairn-ground --listen; --telemetry overrides it
  pose_rate_hz: 10              # divides the telemetry task's rate (50 Hz with the schedule above)
  # MAVLink 2 to an autopilot (docs/mavlink.md); --mavlink ADDR:PORT turns it on without this section:
  # mavlink: {destination: "192.168.1.10:14550", system_id: 1, component_id: 197}

heartbeat:
  enabled: false                # true on the rover: toggles a watchdog GPIO once per healthy major frame
  chip: gpiochip0
  line: 17

realtime:                       # used with --realtime only
  lock_memory: true
  prefault_stack_kib: 1024      # the flight code reaches ~150 KiB of stack (tests/unit/stack_budget: at most 3/4 of this)
  fifo_priority: 80
  cpu: 1                        # -1: no pinning

integrity:                      # the estimator integrity monitor (fsw/integrity) and the decoded-input limits
  policy: reinitialise          # report_only | reinitialise | dead_reckoning
  nis_window: 30                # vision update batches in the sliding NIS window
  nis_confidence: 0.9999        # chi-square quantile of the bound ...
  nis_tolerance: 2.5            # ... times this (a linearised EKF-SLAM runs somewhat above an exact chi-square)
  max_position_m: 10000
  max_speed_mps: 5.0
  reset_inflation: 10.0         # variance multiplier of the re-initialised robot block
  max_gyro_rate_radps: 3.3      # GYRO_RATES carries +-3.2767 rad/s: beyond it (or NaN) a decoded value is refused
  max_wheel_speed_mps: 5.0
  max_sample_time_ahead_s: 0.002  # a CAN sample stamped later than the clock (a timestamp jump forward) is refused,
  max_sample_reorder_s: 0.0       # and one this far behind its stream's newest (a jump backward): fsw/integrity
