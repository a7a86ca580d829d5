#pragma once
// Shared helpers of the rigid-body tests: seeded scenes, central finite differences, PSD checks.
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <random>
#include <vector>

#include "cairn/core/point_quaternion.hpp"
#include "cairn/estimation/virtual_observation.hpp"

namespace cairn::estimation::test {

// ‖a − b‖_F / ‖b‖_F, the Jacobian acceptance measure (RB-09: < 1e-6).
template <typename A, typename B>
double relative_error(const A& analytic, const B& numeric) {
  const double denom = numeric.norm();
  return (analytic - numeric).norm() / (denom > 0.0 ? denom : 1.0);
}

// Central differences of f: R^n → R^m around x, step h per coordinate.
template <int M, int N, typename F>
Eigen::Matrix<double, M, N> numeric_jacobian(F&& f, const Eigen::Matrix<double, N, 1>& x, double h = 1e-6) {
  Eigen::Matrix<double, M, N> j;
  for (int k = 0; k < N; ++k) {
    Eigen::Matrix<double, N, 1> xp = x;
    Eigen::Matrix<double, N, 1> xm = x;
    xp[k] += h;
    xm[k] -= h;
    j.col(k) = (f(xp) - f(xm)) / (2.0 * h);
  }
  return j;
}

inline double min_eigenvalue(const Eigen::MatrixXd& m) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (m + m.transpose()), Eigen::EigenvaluesOnly);
  return eig.eigenvalues()[0];
}

inline Eigen::Vector4d random_unit_quaternion(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector4d q(n(rng), n(rng), n(rng), n(rng));
  q.normalize();
  return q[0] < 0.0 ? Eigen::Vector4d(-q) : q;
}

inline Eigen::Matrix3d random_spd3(std::mt19937_64& rng, double sigma) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Matrix3d a;
  for (int i = 0; i < 9; ++i) a(i) = n(rng);
  return sigma * sigma * (a * a.transpose() / 3.0 + 0.2 * Eigen::Matrix3d::Identity());
}

// A landmark of `count` body points spread ~`radius` about its origin, seen by a camera at ~`depth`.
struct BodyScene {
  PointQuaternion eta_cam_land;  // truth
  std::vector<Eigen::Vector3d> body;
};

inline BodyScene make_body_scene(std::mt19937_64& rng, int count, double radius = 0.5, double depth = 4.0) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  BodyScene s;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i = 0; i < count; ++i) {
    s.body.emplace_back(radius * u(rng), radius * u(rng), radius * u(rng));
    mean += s.body.back();
  }
  mean /= count;
  for (auto& b : s.body) b -= mean;
  s.eta_cam_land.q = random_unit_quaternion(rng);
  s.eta_cam_land.t = Eigen::Vector3d(0.3 * u(rng), 0.3 * u(rng), depth + 0.5 * u(rng));
  return s;
}

inline Eigen::Vector2d project(const Eigen::Vector3d& p) { return Eigen::Vector2d(p.x() / p.z(), p.y() / p.z()); }

// Exact (noise-free) observations of a scene with the given noise models attached.
inline std::vector<BodyPointObservation> observe(const BodyScene& s, double pixel_sigma, double body_sigma) {
  std::vector<BodyPointObservation> obs;
  for (const auto& b : s.body) {
    BodyPointObservation o;
    o.body_point = b;
    o.body_point_covariance = body_sigma * body_sigma * Eigen::Matrix3d::Identity();
    o.uv = project(s.eta_cam_land.transop(b));
    o.uv_covariance = pixel_sigma * pixel_sigma * Eigen::Matrix2d::Identity();
    obs.push_back(o);
  }
  return obs;
}

// 6-D local error of an estimate against the truth, in the parametrisation of virtual_observation.hpp:
// quat_exp(δθ)·q_true = q_est, δt = t_est − t_true.
inline Vector6d local_error(const PointQuaternion& estimate, const PointQuaternion& truth) {
  Eigen::Vector4d dq = quat_multiply(estimate.q, quat_inverse(truth.q));
  if (dq[0] < 0.0) dq = -dq;
  const Eigen::AngleAxisd aa(to_eigen_quaternion(dq).normalized());
  Vector6d e;
  e.head<3>() = estimate.t - truth.t;
  e.tail<3>() = aa.angle() * aa.axis();
  return e;
}

}  // namespace cairn::estimation::test
