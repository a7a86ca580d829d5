#include "cairn/bench/synthetic_filter.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <random>

#include "cairn/bench/cpu_time.hpp"

namespace cairn::bench {

namespace est = estimation;

bool SyntheticFilter::init(int landmarks, int width, int block_rows, int rows) {
  const int n = 13 + width * landmarks;
  if (state.init(std::max(n, 64)) != Status::kOk) return false;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  x[3] = 1.0;
  quats.assign(1, 3);
  for (int l = 0; l < landmarks && width == 7; ++l) {
    x[13 + 7 * l + 3] = 1.0;
    quats.push_back(13 + 7 * l + 3);
  }
  Eigen::MatrixXd p0 = Eigen::MatrixXd::Constant(n, n, config.cov_off_diagonal);
  p0.diagonal().array() += config.cov_diagonal;
  if (state.reset(x.data(), est::view(p0)) != Status::kOk) return false;
  std::mt19937 rng(5);
  std::normal_distribution<double> nd;
  std::uniform_int_distribution<int> pick(0, landmarks - 1);
  blocks.clear();
  for (int r = 0; r + block_rows <= rows; r += block_rows) {
    est::MeasurementBlock b;
    b.reset(width == 7 ? est::MeasurementKind::kRigidBodyPose : est::MeasurementKind::kXyzPoint, 0, block_rows,
            std::min(block_rows, 6));
    const int c0 = b.add_segment(0, 7);
    const int c1 = b.add_segment(13 + width * pick(rng), width);
    for (int i = 0; i < block_rows; ++i) {
      for (int k = 0; k < 7; ++k) b.h(i, c0 + k) = nd(rng) * 0.1;
      for (int k = 0; k < width; ++k) b.h(i, c1 + k) = nd(rng) * 0.1;
    }
    b.r.topLeftCorner(block_rows, block_rows).setIdentity();
    b.s_regularization = 1e-9;
    blocks.push_back(b);
  }
  cfg.chi2_gate.fill(1e30);
  pred.x.resize(13);
  pred.f.resize(13, 13);
  pred.q.resize(13, 13);
  return true;
}

bool SyntheticFilter::predict_update() {
  const Eigen::Map<const Eigen::VectorXd> xr(state.mean_data(), 13);
  if (model.predict(xr, est::MotionInput{}, config.dt, pred) != Status::kOk) return false;
  const est::ConstMatrixView q = est::view(pred.q);
  if (state.transform_block(0, 13, 13, est::view(pred.f), pred.x.data(), &q) != Status::kOk) return false;
  est::UpdateResult res;
  return est::batched_update(state, blocks, quats, cfg, res) == Status::kOk;
}

double predict_update_ms(const SyntheticFilterConfig& config, int landmarks, int width, int block_rows, int rows,
                         int reps) {
  SyntheticFilter f(config);
  if (!f.init(landmarks, width, block_rows, rows) || !f.predict_update()) return -1.0;
  bool refused = false;
  const double best = min_thread_cpu_ms(reps, [&] { refused = !f.predict_update() || refused; });
  return refused ? -1.0 : best;
}

}  // namespace cairn::bench
