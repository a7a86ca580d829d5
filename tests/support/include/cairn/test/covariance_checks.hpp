#pragma once
// Test helpers for the covariance health tests: an indefinite covariance that no variance or 2×2 minor shows, and
// the whole covariance in minimal coordinates (each quaternion as its three attitude errors) to check it densely.
// Header-only; the dense matrices allocate, so keep them outside allocation guards.
#include <cmath>

#include <Eigen/Dense>

#include "cairn/core/point_quaternion.hpp"
#include "cairn/estimation/ekf_state.hpp"
#include "cairn/estimation/landmark_table.hpp"

namespace cairn::test {

// Coordinates a, b and c lose every other correlation and get correlations 0.9, 0.9 and −0.9 with each other:
// each pair is a valid 2×2 covariance, the three together are indefinite.
inline void inject_indefinite_triple(estimation::EkfState& s, int a, int b, int c) {
  for (int k : {a, b, c}) {
    for (int j = 0; j < s.dim(); ++j) {
      if (j != k) s.set_cov(k, j, 0.0);
    }
  }
  const double sa = std::sqrt(s.cov(a, a)), sb = std::sqrt(s.cov(b, b)), sc = std::sqrt(s.cov(c, c));
  s.set_cov(a, b, 0.9 * sa * sb);
  s.set_cov(a, c, 0.9 * sa * sc);
  s.set_cov(b, c, -0.9 * sb * sc);
}

// T P Tᵀ over the robot block (pose first, its quaternion at robot::kQuaternion) and every landmark of the table,
// with δθ = 2 vec(q̂* ⊗ δq) for each quaternion.
inline Eigen::MatrixXd minimal_covariance(const estimation::EkfState& state, const estimation::LandmarkTable& table,
                                          int robot_dim) {
  namespace est = estimation;
  const int n = state.dim();
  Eigen::MatrixXd t = Eigen::MatrixXd::Zero(n, n);
  int r = 0;
  auto plain = [&](int off, int w) {
    for (int i = 0; i < w; ++i) t(r++, off + i) = 1.0;
  };
  auto quat = [&](int off) {
    t.block(r, off, 3, 4) = 2.0 * quat_left_matrix(quat_conjugate(state.segment<4>(off))).bottomRows<3>();
    r += 3;
  };
  plain(est::robot::kPosition, 3);
  quat(est::robot::kQuaternion);
  plain(est::robot::kPoseDim, robot_dim - est::robot::kPoseDim);
  for (const est::LandmarkEntry& e : table.entries()) {
    if (e.type == est::LandmarkType::kRigidBody) {
      plain(e.offset + est::rigid_body::kPosition, 3);
      quat(e.offset + est::rigid_body::kQuaternion);
    } else {
      plain(e.offset, e.dim());
    }
  }
  const Eigen::MatrixXd tm = t.topRows(r);
  return tm * state.covariance_dense() * tm.transpose();
}

// The smallest eigenvalue of the correlation matrix of a covariance (scale-free).
inline double smallest_correlation_eigenvalue(const Eigen::MatrixXd& m) {
  const Eigen::VectorXd d = m.diagonal().cwiseSqrt().cwiseInverse();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(d.asDiagonal() * m * d.asDiagonal(),
                                                          Eigen::EigenvaluesOnly);
  return eig.eigenvalues().minCoeff();
}

}  // namespace cairn::test
