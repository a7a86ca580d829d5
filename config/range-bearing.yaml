# cairn range-bearing pipeline: the settings of the planar EKF-SLAM that `cairn-slam` / `cairn-mrclam slam` run on
# recordings with point detections (MRCLAM's barcode camera, Victoria Park's laser trees, ...). One file for every
# recording: nothing here describes a sensor or a vehicle. What differs between recordings is calibration (the
# range sensor's model and noise, the odometry's scales and noise densities) and lives in the recording
# (recording.yaml `calibration:`, docs/recording-format.md). Every key is documented in docs/configuration.md
# ("Range-bearing settings"); unknown keys are errors. `--config FILE` gives another file, `--set KEY=VALUE` one value.
format: cairn-range-bearing-config
version: 1

association:
  # χ² gate of the update, and nearest neighbour's acceptance region (detections without an id): a sighting of
  # its landmark falls inside with this probability. χ²(2) quantile 9.21, χ²(3) 11.34. The textbook 99 % gate.
  gate_probability: 0.99
  # Nearest neighbour: a detection outside this region of every landmark starts a new landmark; between the gate
  # and it, it is ambiguous and dropped. χ²(2) quantile 27.6 (1 - 1e-6: a sighting of a mapped landmark lands
  # beyond it once in a million). Chosen default; on Victoria Park 1 - 1e-3 ... 1 - 1e-7 give 4.196-4.203 m
  # against GPS, 1 - 1e-9 4.271 m (measured, docs/real-data.md). MRCLAM's detections all carry an id.
  new_landmark_probability: 0.999999

robust:
  # Beyond this Mahalanobis distance a sighting's R is scaled by NIS / huber_k², so that its NIS drops to about
  # huber_k² (Huber's weight: the pull of a large residual is bounded, not cut off). 1.345 is Huber's constant for
  # 95 % efficiency at the normal distribution (Huber 1964; Hampel et al. 1986). The barcode ranges are heavy-tailed.
  huber_k: 1.345
  # A sighting beyond this quantile (χ²(2) 27.6, about 5σ) is dropped, not down-weighted: the same one-in-a-million
  # line as new_landmark_probability. Chosen default.
  reject_probability: 0.999999

landmarks:
  # A landmark started from a detection without an id (nearest neighbour) that is seen fewer than
  # probation_min_hits times in the probation_scans scans after its creation is clutter and removed. Identified
  # landmarks (the detector gave their id) are never on probation. Chosen default: a real landmark in range is
  # seen in most scans; 3 of 20 removes one-off returns and keeps anything seen repeatedly.
  probation_scans: 20
  probation_min_hits: 3
  # Planar mode: the landmark height is not observed; it is set to the sensor's and given this σ so that the
  # covariance stays positive definite (any value ≫ the planar errors; it never enters the 2-row updates).
  height_sigma_m: 1.0

filter:
  # EKF states: the robot block (7, +1 with the turn bias) and up to 512 landmarks of 3 states. A map larger than
  # that gets no more landmarks; Victoria Park's stays below 425 (measured), MRCLAM's has 15. Chosen default: the
  # cost of an update is that of the states in use, the capacity only sizes the covariance (19 MB).
  state_capacity: 1544
  # The start pose is given (ground truth at the first frame, or the recording's initial_pose): 1 mm, and 1e-4 on
  # the other pose states. A prior, not a fitted value; any value much below the odometry's first-second error.
  initial_position_sigma_m: 0.001
  initial_attitude_sigma: 0.0001
  # Planar mode: z, q_x and q_y get this random walk (per √s) so that P stays positive definite; their mean
  # stays exactly 0 (docs/real-data.md, "Planar mode").
  planar_hold_sigma: 1.0e-5
  # Differential drive: estimate the odometry's turn per metre k (unequal wheel diameters: a veer that white
  # rate noise cannot describe) as an 8th robot state; its prior σ and random walk are the vehicle's calibration.
  # The Ackermann model has no such state.
  estimate_turn_bias: true

fastslam:
  # `--estimator fastslam2` (docs/estimators.md): only what the EKF has no counterpart for; its noise, gates,
  # robust weighting and the recording's calibration are the EKF's above. `--particles`, `--seed`,
  # `--resample-threshold` and `--turn-bias` override these.
  # M. The M of the comparison with the EKF. Measured on MRCLAM Dataset 6 (three seeds each, docs/estimators.md):
  # M = 100 is better than M = 30 on two of the five robots, worse on two, and costs 3.3x the time; M = 10 is
  # 1.2-1.5x worse than M = 30 on four robots.
  particles: 30
  # The draws. Any value: one seed gives one trajectory; the bench reports the mean over seeds 1, 2, 3.
  seed: 1
  # Resample when the effective sample size N_eff falls below this fraction of M: the usual N_eff < M/2 rule
  # (Doucet, Godsill and Andrieu 2000, "On sequential Monte Carlo sampling methods for Bayesian filtering");
  # 1 resamples after every scan, as the FastSLAM digest does. Chosen default, not fitted.
  resample_threshold: 0.5
  # Differential drive: carry the turn-per-metre state (its prior and walk are the recording's calibration) as a
  # Gaussian of each particle. Off: measured better on one of the five MRCLAM robots, worse on two and about even
  # on two (docs/estimators.md).
  estimate_turn_bias: false
rbpf:
  # `--estimator rbpf` (docs/estimators.md): seed 004's RBPF, FastSLAM 1.0 with tracking before integration
  # (fsw/particle rbpf.hpp); the same keys as fastslam above, the same overrides. Range-bearing recordings carry
  # no descriptors: the RBPF associates by the detection's id (MRCLAM) or by maximum likelihood in the gate.
  # M. Seed 004's own M: "100 particles" (digest §4.3, Fig. 4).
  particles: 100
  # The draws. Any value: one seed gives one trajectory; the bench reports the mean over seeds 1, 2, 3.
  seed: 1
  # The N_eff < M/2 rule, as fastslam above: seed 004 does not describe its resampling (digest §4.2.2).
  resample_threshold: 0.5
  # As fastslam above; seed 004's robot (a B21r) has no such state.
  estimate_turn_bias: false
