#pragma once
// The synthetic EKF frame that cairn-bench-ekf and cairn-bench-paper-table (Fig. 7) time: a filter of dimension
// n = 13 + width · landmarks (the 13-state camera, then XYZ points of width 3 or rigid bodies of width 7), one
// frame of measurement blocks of `block_rows` rows each touching the camera pose and one landmark, a
// constant-velocity prediction and a batched update with the χ² gate open. Each bench keeps its own motion noise,
// frame interval and initial covariance (SyntheticFilterConfig). Timings are thread CPU time (cpu_time.hpp).
#include <vector>

#include "cairn/estimation/constant_velocity_model.hpp"
#include "cairn/estimation/ekf_state.hpp"
#include "cairn/estimation/ekf_update.hpp"

namespace cairn::bench {

struct SyntheticFilterConfig {
  estimation::ConstantVelocityConfig motion;
  double dt = 1.0 / 30;            // s, the frame interval of the prediction
  double cov_diagonal = 1e-2;      // added to the diagonal of the initial covariance
  double cov_off_diagonal = 0.0;   // every entry of the initial covariance before that (a dense, correlated map)
};

struct SyntheticFilter {
  explicit SyntheticFilter(const SyntheticFilterConfig& c) : config(c), model(c.motion) {}

  // False if the state refuses the size or the initial covariance.
  [[nodiscard]] bool init(int landmarks, int width, int block_rows, int rows);
  // One predict + update; false if the filter refused the frame.
  [[nodiscard]] bool predict_update();

  SyntheticFilterConfig config;
  estimation::EkfState state;
  estimation::ConstantVelocityModel model;
  estimation::MotionPrediction pred;
  std::vector<estimation::MeasurementBlock> blocks;
  std::vector<int> quats;
  estimation::UpdateConfig cfg;
};

// The minimum over `reps` of one predict + update after a warm-up frame (page faults); negative if the filter
// refused the size or a frame.
[[nodiscard]] double predict_update_ms(const SyntheticFilterConfig& config, int landmarks, int width, int block_rows,
                                       int rows, int reps);

}  // namespace cairn::bench
