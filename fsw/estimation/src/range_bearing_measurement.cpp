// Range-bearing point observation with analytic Jacobians and correlated initialisation (see the header).
#include "cairn/estimation/range_bearing_measurement.hpp"

#include <cmath>
#include <numbers>

#include "cairn/estimation/estimator.hpp"
#include "block_covariance.hpp"

namespace cairn::estimation {
namespace {

constexpr double kMinDistance = 1e-3;  // m: below this the bearing is undefined

Eigen::Matrix2d rot2(double a) noexcept {
  Eigen::Matrix2d r;
  r << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
  return r;
}
Eigen::Matrix2d rot2_derivative(double a) noexcept {
  Eigen::Matrix2d r;
  r << -std::sin(a), -std::cos(a), std::cos(a), -std::sin(a);
  return r;
}

}  // namespace

double wrap_angle(double a) noexcept {
  constexpr double two_pi = 2.0 * std::numbers::pi;
  a = std::remainder(a, two_pi);  // [−π, π]
  return a <= -std::numbers::pi ? a + two_pi : a;
}

double quat_yaw(const Eigen::Vector4d& q) noexcept {
  const double a = 2.0 * (q(0) * q(3) + q(1) * q(2));
  const double b = q(0) * q(0) + q(1) * q(1) - q(2) * q(2) - q(3) * q(3);
  return std::atan2(a, b);
}

Eigen::Matrix<double, 1, 4> d_quat_yaw(const Eigen::Vector4d& q) noexcept {
  const double a = 2.0 * (q(0) * q(3) + q(1) * q(2));
  const double b = q(0) * q(0) + q(1) * q(1) - q(2) * q(2) - q(3) * q(3);
  const Eigen::Matrix<double, 1, 4> da(2.0 * q(3), 2.0 * q(2), 2.0 * q(1), 2.0 * q(0));
  const Eigen::Matrix<double, 1, 4> db(2.0 * q(0), 2.0 * q(1), -2.0 * q(2), -2.0 * q(3));
  const double n = a * a + b * b;
  if (!(n > 0.0)) return Eigen::Matrix<double, 1, 4>::Zero();
  return (b * da - a * db) / n;
}

bool predict_range_bearing(const RangeBearingSensor& sensor, const PointQuaternion& eta, const Eigen::Vector3d& l,
                           Eigen::Vector3d& z, Matrix3x7d* h_pose, Eigen::Matrix3d* h_point) noexcept {
  z.setZero();
  if (sensor.planar) {
    const double psi = quat_yaw(eta.q);
    const double psi_s = quat_yaw(sensor.eta_body_sensor.q);
    const Eigen::Vector2d s = sensor.eta_body_sensor.t.head<2>();
    const Eigen::Vector2d d = l.head<2>() - eta.t.head<2>() - rot2(psi) * s;
    const double rho2 = d.squaredNorm();
    const double rho = std::sqrt(rho2);
    if (!(rho >= kMinDistance)) return false;
    z(0) = rho;
    z(1) = wrap_angle(std::atan2(d.y(), d.x()) - psi - psi_s);
    const Eigen::RowVector2d drho_dd = d.transpose() / rho;
    const Eigen::RowVector2d dbeta_dd(-d.y() / rho2, d.x() / rho2);
    const Eigen::Vector2d dd_dpsi = -rot2_derivative(psi) * s;
    if (h_pose != nullptr) {
      h_pose->setZero();
      h_pose->block<1, 2>(0, 0) = -drho_dd;
      h_pose->block<1, 2>(1, 0) = -dbeta_dd;
      const Eigen::Matrix<double, 1, 4> dpsi_dq = d_quat_yaw(eta.q);
      h_pose->block<1, 4>(0, 3) = drho_dd.dot(dd_dpsi) * dpsi_dq;
      h_pose->block<1, 4>(1, 3) = (dbeta_dd.dot(dd_dpsi) - 1.0) * dpsi_dq;
    }
    if (h_point != nullptr) {
      h_point->setZero();
      h_point->block<1, 2>(0, 0) = drho_dd;
      h_point->block<1, 2>(1, 0) = dbeta_dd;
    }
    return true;
  }
  const Eigen::Matrix3d rs_t = sensor.eta_body_sensor.rotation().transpose();
  const Eigen::Vector3d p = rs_t * (eta.inv_transop(l) - sensor.eta_body_sensor.t);
  const double h2 = p.head<2>().squaredNorm();
  const double h = std::sqrt(h2);
  const double r2 = p.squaredNorm();
  const double r = std::sqrt(r2);
  if (!(h >= kMinDistance)) return false;
  z << r, std::atan2(p.y(), p.x()), std::atan2(p.z(), h);
  Eigen::Matrix3d dz_dp;
  dz_dp.row(0) = p.transpose() / r;
  dz_dp.row(1) << -p.y() / h2, p.x() / h2, 0.0;
  dz_dp.row(2) << -p.z() * p.x() / (h * r2), -p.z() * p.y() / (h * r2), h / r2;
  const Eigen::Matrix3d dz_db = dz_dp * rs_t;
  if (h_pose != nullptr) *h_pose = dz_db * d_inv_transop_d_eta(eta, l);
  if (h_point != nullptr) *h_point = dz_db * d_inv_transop_d_point(eta);
  return true;
}

bool range_bearing_to_map(const RangeBearingSensor& sensor, const PointQuaternion& eta, const RangeBearing& z,
                          Eigen::Vector3d& l, Matrix3x7d* g_pose, Eigen::Matrix3d* g_z) noexcept {
  if (!(z.range > 0.0) || !std::isfinite(z.range) || !std::isfinite(z.bearing) || !std::isfinite(z.elevation)) {
    return false;
  }
  if (sensor.planar) {
    const double psi = quat_yaw(eta.q);
    const double theta = psi + quat_yaw(sensor.eta_body_sensor.q) + z.bearing;
    const Eigen::Vector2d s = sensor.eta_body_sensor.t.head<2>();
    const Eigen::Vector2d dir(std::cos(theta), std::sin(theta));
    const Eigen::Vector2d dir_perp(-std::sin(theta), std::cos(theta));
    l.head<2>() = eta.t.head<2>() + rot2(psi) * s + z.range * dir;
    l.z() = eta.t.z();
    if (g_pose != nullptr) {
      g_pose->setZero();
      g_pose->block<2, 2>(0, 0).setIdentity();
      (*g_pose)(2, 2) = 1.0;
      const Eigen::Vector2d dl_dpsi = rot2_derivative(psi) * s + z.range * dir_perp;
      g_pose->block<2, 4>(0, 3) = dl_dpsi * d_quat_yaw(eta.q);
    }
    if (g_z != nullptr) {
      g_z->setZero();
      g_z->block<2, 1>(0, 0) = dir;
      g_z->block<2, 1>(0, 1) = z.range * dir_perp;
    }
    return true;
  }
  const double ce = std::cos(z.elevation), se = std::sin(z.elevation);
  const double cb = std::cos(z.bearing), sb = std::sin(z.bearing);
  const Eigen::Vector3d p_s(z.range * ce * cb, z.range * ce * sb, z.range * se);
  const Eigen::Vector3d p_b = sensor.eta_body_sensor.transop(p_s);
  l = eta.transop(p_b);
  if (g_pose != nullptr) *g_pose = d_transop_d_eta(eta, p_b);
  if (g_z != nullptr) {
    Eigen::Matrix3d dps_dz;
    dps_dz.col(0) << ce * cb, ce * sb, se;
    dps_dz.col(1) << -z.range * ce * sb, z.range * ce * cb, 0.0;
    dps_dz.col(2) << -z.range * se * cb, -z.range * se * sb, z.range * ce;
    *g_z = eta.rotation() * sensor.eta_body_sensor.rotation() * dps_dz;
  }
  return true;
}

Status make_range_bearing_block(const EkfState& state, const LandmarkEntry& entry, const RangeBearingSensor& sensor,
                                const RangeBearing& z, const Eigen::Matrix3d& r, MeasurementBlock& out) noexcept {
  if (entry.type != LandmarkType::kXyz || entry.offset + 3 > state.dim()) return Status::kInvalidInput;
  const int rows = range_bearing_rows(sensor);
  if (!std::isfinite(z.range) || !std::isfinite(z.bearing) || !std::isfinite(z.elevation) ||
      !r.topLeftCorner(rows, rows).allFinite()) {
    return Status::kInvalidInput;
  }
  PointQuaternion eta;
  eta.t = state.segment<3>(robot::kPosition);
  eta.q = state.segment<4>(robot::kQuaternion);
  const Eigen::Vector3d l = state.segment<3>(entry.offset);
  Eigen::Vector3d h;
  Matrix3x7d h_pose;
  Eigen::Matrix3d h_point;
  if (!predict_range_bearing(sensor, eta, l, h, &h_pose, &h_point)) return Status::kNumerical;
  out.reset(MeasurementKind::kXyzPoint, entry.id, rows, rows);
  const int c0 = out.add_segment(robot::kPosition, robot::kPoseDim);
  const int c1 = out.add_segment(entry.offset, 3);
  out.h.block(0, c0, rows, robot::kPoseDim) = h_pose.topRows(rows);
  out.h.block(0, c1, rows, 3) = h_point.topRows(rows);
  out.residual(0) = z.range - h(0);
  out.residual(1) = wrap_angle(z.bearing - h(1));
  if (rows == 3) out.residual(2) = z.elevation - h(2);
  out.r.topLeftCorner(rows, rows) = r.topLeftCorner(rows, rows);
  return Status::kOk;
}

void block_innovation(const EkfState& state, const MeasurementBlock& b, Eigen::Matrix3d& s) noexcept {
  const int d = b.dim < 3 ? b.dim : 3;
  const int w = b.total_width();
  BlockCovariance p;
  gather_block_covariance(state, b, p);
  s.setZero();
  const auto h = b.h.topLeftCorner(d, w);
  Eigen::Matrix<double, 3, MeasurementBlock::kMaxColumns> hp;
  hp.topLeftCorner(d, w).noalias() = h.lazyProduct(p.topLeftCorner(w, w));
  s.topLeftCorner(d, d).noalias() = hp.topLeftCorner(d, w).lazyProduct(h.transpose());
  s.topLeftCorner(d, d) += b.r.topLeftCorner(d, d);
}

Result<LandmarkId> add_range_bearing_landmark(Estimator& estimator, const RangeBearingSensor& sensor,
                                              const RangeBearing& z, const Eigen::Matrix3d& r,
                                              const Descriptor& descriptor) noexcept {
  const int rows = range_bearing_rows(sensor);
  if (!r.topLeftCorner(rows, rows).allFinite()) return Status::kInvalidInput;
  const PointQuaternion eta = estimator.robot_pose();
  Eigen::Vector3d l;
  Matrix3x7d g_pose;
  Eigen::Matrix3d g_z;
  if (!range_bearing_to_map(sensor, eta, z, l, &g_pose, &g_z)) return Status::kInvalidInput;
  const EkfState& state = estimator.state();
  const Eigen::Matrix<double, 7, 7> p_pp = state.cov_block<7, 7>(robot::kPosition, robot::kPosition);
  Eigen::Matrix3d r_full = Eigen::Matrix3d::Zero();
  r_full.topLeftCorner(rows, rows) = r.topLeftCorner(rows, rows);
  Eigen::Matrix3d p_ll = g_pose * p_pp * g_pose.transpose() + g_z * r_full * g_z.transpose();
  if (sensor.planar) p_ll(2, 2) += sensor.height_sigma * sensor.height_sigma;
  p_ll = 0.5 * (p_ll + p_ll.transpose()).eval();
  const int n_old = state.dim();
  const Result<LandmarkId> id = estimator.add_xyz_landmark(l, p_ll, descriptor);
  if (!id.ok()) return id;
  const LandmarkEntry* e = estimator.landmark(id.value());
  const int off = e->offset;
  // add_xyz_landmark leaves the new block uncorrelated; P_l• = G_x P_p• makes it the linearised inverse model.
  EkfState& st = estimator.mutable_state();
  for (int c = 0; c < n_old; ++c) {
    Eigen::Matrix<double, 7, 1> p_pc;
    for (int k = 0; k < 7; ++k) p_pc(k) = st.cov(robot::kPosition + k, c);
    const Eigen::Vector3d v = g_pose * p_pc;
    for (int i = 0; i < 3; ++i) st.set_cov(off + i, c, v(i));
  }
  return id;
}

}  // namespace cairn::estimation
