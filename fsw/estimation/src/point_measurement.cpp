// XYZ and inverse-depth point models (spec §6.3, §6.4) with analytic Jacobians.
#include "cairn/estimation/point_measurement.hpp"

#include <cmath>
#include <limits>

namespace cairn::estimation {
namespace {
using inverse_depth::kAnchor;
using inverse_depth::kAzimuth;
using inverse_depth::kElevation;
using inverse_depth::kInverseDistance;

// m(θ, φ) in the level-camera frame and its partial derivatives.
Eigen::Vector3d ray_local(double th, double ph) noexcept {
  return {std::cos(ph) * std::sin(th), -std::sin(ph), std::cos(ph) * std::cos(th)};
}
Eigen::Vector3d ray_local_d_theta(double th, double ph) noexcept {
  return {std::cos(ph) * std::cos(th), 0.0, -std::cos(ph) * std::sin(th)};
}
Eigen::Vector3d ray_local_d_phi(double th, double ph) noexcept {
  return {-std::sin(ph) * std::sin(th), -std::cos(ph), -std::sin(ph) * std::cos(th)};
}

PointQuaternion robot_pose(const EkfState& s) noexcept {
  PointQuaternion e;
  e.t = s.segment<3>(robot::kPosition);
  e.q = s.segment<4>(robot::kQuaternion);
  return e;
}
}  // namespace

Eigen::Matrix3d inverse_depth_frame() noexcept {
  Eigen::Matrix3d f;
  f << 0.0, 0.0, 1.0,  //
      -1.0, 0.0, 0.0,  //
      0.0, -1.0, 0.0;
  return f;
}

Eigen::Vector3d inverse_depth_ray(double theta, double phi) noexcept {
  return inverse_depth_frame() * ray_local(theta, phi);
}

Eigen::Vector3d inverse_depth_point(const Vector6d& id) noexcept {
  return id.segment<3>(kAnchor) + inverse_depth_ray(id[kAzimuth], id[kElevation]) / id[kInverseDistance];
}

Matrix36d d_inverse_depth_point(const Vector6d& id) noexcept {
  const double th = id[kAzimuth], ph = id[kElevation], rho = id[kInverseDistance];
  const Eigen::Matrix3d f = inverse_depth_frame();
  Matrix36d j;
  j.leftCols<3>().setIdentity();
  j.col(kAzimuth) = f * ray_local_d_theta(th, ph) / rho;
  j.col(kElevation) = f * ray_local_d_phi(th, ph) / rho;
  j.col(kInverseDistance) = -f * ray_local(th, ph) / (rho * rho);
  return j;
}

bool predict_map_point(const CameraRig& rig, const PointQuaternion& eta_map_robot, const Eigen::Vector3d& l_map,
                       Eigen::Vector2d& z, Matrix27d* h_pose, Matrix23d* h_point) noexcept {
  if (rig.projection == nullptr) return false;
  const Eigen::Matrix3d rc_t = rig.eta_robot_cam.rotation().transpose();
  const Eigen::Vector3d p_robot = eta_map_robot.inv_transop(l_map);
  const Eigen::Vector3d p_cam = rc_t * (p_robot - rig.eta_robot_cam.t);
  Matrix23d dz_dp;
  if (!rig.projection->project(p_cam, z, &dz_dp)) return false;
  const Matrix23d dz_dprobot = dz_dp * rc_t;
  if (h_pose != nullptr) *h_pose = dz_dprobot * d_inv_transop_d_eta(eta_map_robot, l_map);
  if (h_point != nullptr) *h_point = dz_dprobot * d_inv_transop_d_point(eta_map_robot);
  return true;
}

bool predict_inverse_depth_point(const CameraRig& rig, const PointQuaternion& eta_map_robot, const Vector6d& id,
                                 Eigen::Vector2d& z, Matrix27d* h_pose, Matrix26d* h_id, Matrix23d* dz_du_out) noexcept {
  if (rig.projection == nullptr) return false;
  const double th = id[kAzimuth], ph = id[kElevation], rho = id[kInverseDistance];
  const Eigen::Matrix3d f = inverse_depth_frame();
  const Eigen::Vector3d m = f * ray_local(th, ph);
  const Eigen::Vector3d anchor_rel = id.segment<3>(kAnchor) - eta_map_robot.t;
  const Eigen::Vector3d u = rho * anchor_rel + m;  // ρ (l − t) in the map frame
  const Eigen::Matrix3d rr_t = eta_map_robot.rotation().transpose();
  const Eigen::Matrix3d rc_t = rig.eta_robot_cam.rotation().transpose();
  const Eigen::Vector3d w = rr_t * u;
  const Eigen::Vector3d h_c = rc_t * (w - rho * rig.eta_robot_cam.t);
  Matrix23d dz_dh;
  if (!rig.projection->project(h_c, z, &dz_dh)) return false;
  const Matrix23d dz_du = dz_dh * rc_t * rr_t;
  if (dz_du_out != nullptr) *dz_du_out = dz_du;
  if (h_pose != nullptr) {
    h_pose->leftCols<3>() = -rho * dz_du;
    h_pose->rightCols<4>() = dz_dh * rc_t * d_inv_rotate_d_quat(eta_map_robot.q, u);
  }
  if (h_id != nullptr) {
    h_id->leftCols<3>() = rho * dz_du;
    h_id->col(kAzimuth) = dz_du * (f * ray_local_d_theta(th, ph));
    h_id->col(kElevation) = dz_du * (f * ray_local_d_phi(th, ph));
    h_id->col(kInverseDistance) = dz_du * anchor_rel - dz_dh * (rc_t * rig.eta_robot_cam.t);
  }
  return true;
}

namespace {

// An inverse-depth block's rows on the robot pose and the landmark.
void start_inverse_depth_block(const LandmarkEntry& lm, const Matrix27d& h_pose, const Matrix26d& h_l,
                               MeasurementBlock& out) noexcept {
  out.reset(MeasurementKind::kInverseDepthPoint, lm.id, 2, 2);
  const int c0 = out.add_segment(robot::kPosition, robot::kPoseDim);
  const int c1 = out.add_segment(lm.offset, 6);
  out.h.block<2, 7>(0, c0) = h_pose;
  out.h.block<2, 6>(0, c1) = h_l;
}

}  // namespace

Status make_inverse_depth_block_at(const EkfState& state, const LandmarkEntry& lm, const CameraRig& rig,
                                   const Eigen::Vector2d& z, const Eigen::Matrix2d& r, const Vector6d& id_lin,
                                   MeasurementBlock& out) noexcept {
  if (lm.type != LandmarkType::kInverseDepth) return Status::kUnsupported;
  if (!z.allFinite() || !r.allFinite() || !id_lin.allFinite()) return Status::kInvalidInput;
  Eigen::Vector2d h;
  Matrix27d h_pose;
  Matrix26d h_l;
  if (!predict_inverse_depth_point(rig, robot_pose(state), id_lin, h, &h_pose, &h_l)) return Status::kOutOfRange;
  start_inverse_depth_block(lm, h_pose, h_l, out);
  out.residual.head<2>() = z - h - h_l * (state.segment<6>(lm.offset) - id_lin);
  out.r.topLeftCorner<2, 2>() = r;
  return Status::kOk;
}

Status make_point_block(const EkfState& state, const LandmarkEntry& lm, const CameraRig& rig,
                        const Eigen::Vector2d& z, const Eigen::Matrix2d& r, MeasurementBlock& out,
                        bool second_order) noexcept {
  if (!z.allFinite() || !r.allFinite()) return Status::kInvalidInput;
  const PointQuaternion pose = robot_pose(state);
  Eigen::Vector2d h;
  Matrix27d h_pose;
  Eigen::Matrix2d extra = Eigen::Matrix2d::Zero();  // second-order noise (inverse depth only)
  if (lm.type == LandmarkType::kXyz) {
    Matrix23d h_l;
    if (!predict_map_point(rig, pose, state.segment<3>(lm.offset), h, &h_pose, &h_l)) return Status::kOutOfRange;
    out.reset(MeasurementKind::kXyzPoint, lm.id, 2, 2);
    const int c0 = out.add_segment(robot::kPosition, robot::kPoseDim);
    const int c1 = out.add_segment(lm.offset, 3);
    out.h.block<2, 7>(0, c0) = h_pose;
    out.h.block<2, 3>(0, c1) = h_l;
  } else if (lm.type == LandmarkType::kInverseDepth) {
    Matrix26d h_l;
    Matrix23d dz_du;
    if (!predict_inverse_depth_point(rig, pose, state.segment<6>(lm.offset), h, &h_pose, &h_l, &dz_du)) {
      return Status::kOutOfRange;
    }
    if (second_order) {
      // d = a − t; the moments of δρ·δd for (δρ, δd) jointly Gaussian: E = c, Cov = σ_ρ² Σ_d + c cᵀ.
      const int a = lm.offset + inverse_depth::kAnchor, rho = lm.offset + inverse_depth::kInverseDistance;
      Eigen::Matrix3d sd;
      Eigen::Vector3d c;
      for (int i = 0; i < 3; ++i) {
        c[i] = state.cov(rho, a + i) - state.cov(rho, robot::kPosition + i);
        for (int j = 0; j < 3; ++j) {
          sd(i, j) = state.cov(a + i, a + j) - state.cov(a + i, robot::kPosition + j) -
                     state.cov(robot::kPosition + i, a + j) + state.cov(robot::kPosition + i, robot::kPosition + j);
        }
      }
      h += dz_du * c;
      const Eigen::Matrix2d e = dz_du * (state.cov(rho, rho) * sd + c * c.transpose()) * dz_du.transpose();
      extra = 0.5 * (e + e.transpose());
    }
    start_inverse_depth_block(lm, h_pose, h_l, out);
  } else {
    return Status::kUnsupported;  // rigid bodies have their own models (RB)
  }
  out.residual.head<2>() = z - h;
  out.r.topLeftCorner<2, 2>() = r + extra;
  return Status::kOk;
}

bool inverse_depth_init(const CameraRig& rig, const PointQuaternion& eta_map_robot, const Eigen::Vector2d& z,
                        const Eigen::Matrix2d& r, double rho0, double sigma_rho, InverseDepthInit& out) noexcept {
  if (rig.projection == nullptr || !z.allFinite()) return false;
  Eigen::Vector3d ray_c;
  Eigen::Matrix<double, 3, 2> dray_dz;
  if (!rig.projection->unproject(z, ray_c, &dray_dz)) return false;
  const Eigen::Matrix3d f_t = inverse_depth_frame().transpose();
  const Eigen::Matrix3d rr = eta_map_robot.rotation();
  const Eigen::Matrix3d rc = rig.eta_robot_cam.rotation();
  const Eigen::Vector3d c = rc * ray_c;         // ray in the robot frame
  const Eigen::Vector3d h = f_t * (rr * c);     // ray in the level-camera frame
  const double r2 = h.x() * h.x() + h.z() * h.z();
  const double rxz = std::sqrt(r2);
  if (!(rxz > 1e-12)) return false;  // straight up or down: the parametrisation is singular
  const double theta = std::atan2(h.x(), h.z());
  const double phi = std::atan2(-h.y(), rxz);
  // ∂(θ, φ)/∂h.
  Eigen::Matrix<double, 2, 3> dang_dh;
  const double n2 = r2 + h.y() * h.y();
  dang_dh << h.z() / r2, 0.0, -h.x() / r2,  //
      h.y() * h.x() / (rxz * n2), -rxz / n2, h.y() * h.z() / (rxz * n2);

  out.id.segment<3>(kAnchor) = eta_map_robot.transop(rig.eta_robot_cam.t);  // camera centre
  out.id[kAzimuth] = theta;
  out.id[kElevation] = phi;
  out.id[kInverseDistance] = rho0;

  out.j_pose.setZero();
  out.j_pose.block<3, 3>(kAnchor, 0).setIdentity();
  out.j_pose.block<3, 4>(kAnchor, 3) = d_rotate_d_quat(eta_map_robot.q, rig.eta_robot_cam.t);
  out.j_pose.block<2, 4>(kAzimuth, 3) = dang_dh * f_t * d_rotate_d_quat(eta_map_robot.q, c);

  Eigen::Matrix<double, 6, 2> j_z = Eigen::Matrix<double, 6, 2>::Zero();
  j_z.block<2, 2>(kAzimuth, 0) = dang_dh * f_t * rr * rc * dray_dz;
  out.noise = j_z * r * j_z.transpose();
  out.noise(kInverseDistance, kInverseDistance) += sigma_rho * sigma_rho;
  return out.id.allFinite() && out.noise.allFinite();
}

double inverse_depth_linearity_index(const Vector6d& id, double sigma_rho, const Eigen::Vector3d& camera_centre) noexcept {
  const double rho = id[kInverseDistance];
  const Eigen::Vector3d m = inverse_depth_ray(id[kAzimuth], id[kElevation]);
  const Eigen::Vector3d p = inverse_depth_point(id);
  const Eigen::Vector3d hc = p - camera_centre;
  const double d1 = hc.norm();
  if (!(rho > 0.0) || !(d1 > 0.0)) return std::numeric_limits<double>::infinity();
  const double sigma_d = sigma_rho / (rho * rho);
  const double cos_alpha = m.dot(hc) / d1;
  return 4.0 * sigma_d / d1 * std::abs(cos_alpha);
}

}  // namespace cairn::estimation
