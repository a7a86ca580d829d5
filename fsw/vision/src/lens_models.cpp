// The three lens models (pinhole serving two distortion kinds) and the factory. Conventions follow OpenCV's calib3d, fisheye and ccalib/omnidir
// modules so that OpenCV serves as the test oracle; the analytic Jacobians are derived from the same formulas.
#include "cairn/vision/lens_models.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace cairn::vision {
namespace {

constexpr double kResidualTolerance = 1e-14;  // normalised image units; ~1e-11 px at f = 1000 px

struct RadTan {
  double k1, k2, k3, p1, p2;
  double weight_x = 1.0;  // r² = weight_x x² + weight_y y² (pixel radii: fx², fy²); tangential terms need 1, 1
  double weight_y = 1.0;
};

// Radial distortion with r² measured in pixels of the undistorted image (kPinholeRadialPixel), and its Jacobian.
void distort_weighted_radial(const RadTan& d, double x, double y, double& xd, double& yd, Eigen::Matrix2d* jac) noexcept {
  const double r2 = d.weight_x * x * x + d.weight_y * y * y;
  const double radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  xd = x * radial;
  yd = y * radial;
  if (jac != nullptr) {
    const double dradial_dr2 = d.k1 + r2 * (2.0 * d.k2 + 3.0 * d.k3 * r2);
    (*jac)(0, 0) = radial + 2.0 * d.weight_x * x * x * dradial_dr2;
    (*jac)(0, 1) = 2.0 * d.weight_y * x * y * dradial_dr2;
    (*jac)(1, 0) = 2.0 * d.weight_x * x * y * dradial_dr2;
    (*jac)(1, 1) = radial + 2.0 * d.weight_y * y * y * dradial_dr2;
  }
}

// Radial-tangential distortion of a normalised point and its 2x2 Jacobian (Brown-Conrady, OpenCV order).
void distort(const RadTan& d, double x, double y, double& xd, double& yd, Eigen::Matrix2d* jac) noexcept {
  if (d.weight_x != 1.0 || d.weight_y != 1.0) {
    distort_weighted_radial(d, x, y, xd, yd, jac);
    return;
  }
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  xd = x * radial + 2.0 * d.p1 * x * y + d.p2 * (r2 + 2.0 * x * x);
  yd = y * radial + d.p1 * (r2 + 2.0 * y * y) + 2.0 * d.p2 * x * y;
  if (jac != nullptr) {
    const double dradial_dr2 = d.k1 + r2 * (2.0 * d.k2 + 3.0 * d.k3 * r2);
    (*jac)(0, 0) = radial + 2.0 * x * x * dradial_dr2 + 2.0 * d.p1 * y + 6.0 * d.p2 * x;
    (*jac)(0, 1) = 2.0 * x * y * dradial_dr2 + 2.0 * d.p1 * x + 2.0 * d.p2 * y;
    (*jac)(1, 0) = 2.0 * x * y * dradial_dr2 + 2.0 * d.p1 * x + 2.0 * d.p2 * y;
    (*jac)(1, 1) = radial + 2.0 * y * y * dradial_dr2 + 6.0 * d.p1 * y + 2.0 * d.p2 * x;
  }
}

// Inverts distort() by Newton's method from the distorted point (bounded; convergence checked on the residual).
Status undistort(const RadTan& d, double xd, double yd, double& x, double& y) noexcept {
  x = xd;
  y = yd;
  const double tolerance = kResidualTolerance * (1.0 + std::abs(xd) + std::abs(yd));
  for (int i = 0; i < LensModel::kMaxUnprojectIterations; ++i) {
    double fx = 0.0;
    double fy = 0.0;
    Eigen::Matrix2d jac;
    distort(d, x, y, fx, fy, &jac);
    fx -= xd;
    fy -= yd;
    if (std::abs(fx) <= tolerance && std::abs(fy) <= tolerance) return Status::kOk;
    const double det = jac(0, 0) * jac(1, 1) - jac(0, 1) * jac(1, 0);
    if (!(det > 1e-12)) return Status::kNumerical;  // at or past a fold of the distortion
    x -= (jac(1, 1) * fx - jac(0, 1) * fy) / det;
    y -= (jac(0, 0) * fy - jac(1, 0) * fx) / det;
    if (!std::isfinite(x) || !std::isfinite(y)) return Status::kNumerical;
  }
  return Status::kNumerical;
}

// Largest radius (normalised) up to which r·(1+k1r²+k2r⁴+k3r⁶) increases: beyond it the model folds and a
// projection is ambiguous. A bounded scan at construction; infinity when monotonic over the scanned range.
double radial_monotonic_limit(double k1, double k2, double k3, double r_scan_max) noexcept {
  constexpr int kSteps = 2000;
  for (int i = 1; i <= kSteps; ++i) {
    const double r = r_scan_max * i / kSteps;
    const double r2 = r * r;
    if (1.0 + r2 * (3.0 * k1 + r2 * (5.0 * k2 + r2 * 7.0 * k3)) <= 0.0) return r_scan_max * (i - 1) / kSteps;
  }
  return HUGE_VAL;
}

bool finite_params(const LensParams& p) noexcept {
  bool finite = std::isfinite(p.fx) && std::isfinite(p.fy) && std::isfinite(p.cx) && std::isfinite(p.cy) &&
                std::isfinite(p.skew) && std::isfinite(p.xi);
  for (double k : p.distortion) finite = finite && std::isfinite(k);
  return finite && p.fx > 0.0 && p.fy > 0.0 && p.width > 0 && p.height > 0;
}

RadTan radtan_of(const LensParams& p, bool with_k3) noexcept {
  if (p.kind == LensKind::kPinholeRadialPixel) {
    return RadTan{p.distortion[0], p.distortion[1], 0.0, 0.0, 0.0, p.fx * p.fx, p.fy * p.fy};
  }
  return RadTan{p.distortion[0], p.distortion[1], with_k3 ? p.distortion[4] : 0.0, p.distortion[2], p.distortion[3]};
}

bool finite3(const Eigen::Vector3d& v) noexcept { return v.allFinite(); }

}  // namespace

// ---------------------------------------------------------------------------------------------------------------
// Pinhole + radial-tangential.

PinholeRadTan::PinholeRadTan(const LensParams& params) noexcept : params_(params) {
  const RadTan d = radtan_of(params, true);
  weight_x_ = d.weight_x;
  weight_y_ = d.weight_y;
  // The scan reaches r = 20 (87° off axis; 20 fx pixels for pixel radii): far past any pinhole lens's field.
  const double r = radial_monotonic_limit(d.k1, d.k2, d.k3, 20.0 * std::sqrt(std::max(weight_x_, weight_y_)));
  max_r2_ = r * r;
}

Status PinholeRadTan::validate(const LensParams& params) noexcept {
  const bool kind = params.kind == LensKind::kPinholeRadTan || params.kind == LensKind::kPinholeRadialPixel;
  return kind && finite_params(params) ? Status::kOk : Status::kConfig;
}

Status PinholeRadTan::project(const Eigen::Vector3d& p_c, Eigen::Vector2d& uv, Jacobian23* d_uv_d_p) const noexcept {
  if (!finite3(p_c)) return Status::kInvalidInput;
  const double z = p_c.z();
  if (!(z > 0.0)) return Status::kOutOfRange;
  const double inv_z = 1.0 / z;
  const double x = p_c.x() * inv_z;
  const double y = p_c.y() * inv_z;
  if (!(weight_x_ * x * x + weight_y_ * y * y < max_r2_)) return Status::kOutOfRange;
  double xd = 0.0;
  double yd = 0.0;
  Eigen::Matrix2d jd;
  distort(radtan_of(params_, true), x, y, xd, yd, d_uv_d_p != nullptr ? &jd : nullptr);
  uv.x() = params_.fx * xd + params_.cx;
  uv.y() = params_.fy * yd + params_.cy;
  if (d_uv_d_p != nullptr) {
    Jacobian23 d_xy_d_p;
    d_xy_d_p << inv_z, 0.0, -x * inv_z, 0.0, inv_z, -y * inv_z;
    jd.row(0) *= params_.fx;
    jd.row(1) *= params_.fy;
    d_uv_d_p->noalias() = jd * d_xy_d_p;
  }
  return Status::kOk;
}

Status PinholeRadTan::unproject(const Eigen::Vector2d& uv, Eigen::Vector3d& bearing) const noexcept {
  if (!uv.allFinite()) return Status::kInvalidInput;
  double x = 0.0;
  double y = 0.0;
  const Status s = undistort(radtan_of(params_, true), (uv.x() - params_.cx) / params_.fx,
                             (uv.y() - params_.cy) / params_.fy, x, y);
  if (!ok(s)) return s;
  if (!(weight_x_ * x * x + weight_y_ * y * y < max_r2_)) return Status::kOutOfRange;
  bearing = Eigen::Vector3d(x, y, 1.0).normalized();
  return Status::kOk;
}

// ---------------------------------------------------------------------------------------------------------------
// Kannala-Brandt.

namespace {

// θd(θ) and dθd/dθ (Kannala & Brandt 2006, Eq. 6; OpenCV fisheye).
void kb_theta_d(const LensParams& p, double theta, double& theta_d, double& d_theta_d) noexcept {
  const double t2 = theta * theta;
  const double k1 = p.distortion[0];
  const double k2 = p.distortion[1];
  const double k3 = p.distortion[2];
  const double k4 = p.distortion[3];
  theta_d = theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))));
  d_theta_d = 1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + t2 * 9.0 * k4)));
}

}  // namespace

KannalaBrandt::KannalaBrandt(const LensParams& params) noexcept : params_(params), max_theta_(std::numbers::pi) {
  constexpr int kSteps = 2000;
  for (int i = 1; i <= kSteps; ++i) {
    double td = 0.0;
    double dtd = 0.0;
    kb_theta_d(params, std::numbers::pi * i / kSteps, td, dtd);
    if (dtd <= 0.0) {
      max_theta_ = std::numbers::pi * (i - 1) / kSteps;
      break;
    }
  }
}

Status KannalaBrandt::validate(const LensParams& params) noexcept {
  return params.kind == LensKind::kKannalaBrandt && finite_params(params) ? Status::kOk : Status::kConfig;
}

Status KannalaBrandt::project(const Eigen::Vector3d& p_c, Eigen::Vector2d& uv, Jacobian23* d_uv_d_p) const noexcept {
  if (!finite3(p_c)) return Status::kInvalidInput;
  const double X = p_c.x();
  const double Y = p_c.y();
  const double Z = p_c.z();
  const double rho2 = X * X + Y * Y;
  const double rho = std::sqrt(rho2);
  if (rho <= 1e-9 * Z) {
    // On the axis θd/ρ -> 1/Z; the linearisation's error is O(θ²) < 1e-18.
    uv.x() = params_.fx * X / Z + params_.cx;
    uv.y() = params_.fy * Y / Z + params_.cy;
    if (d_uv_d_p != nullptr) {
      *d_uv_d_p << params_.fx / Z, 0.0, -params_.fx * X / (Z * Z), 0.0, params_.fy / Z, -params_.fy * Y / (Z * Z);
    }
    return Status::kOk;
  }
  if (!(rho > 0.0)) return Status::kOutOfRange;  // the origin, or straight behind
  const double theta = std::atan2(rho, Z);
  if (!(theta < max_theta_)) return Status::kOutOfRange;
  double td = 0.0;
  double dtd = 0.0;
  kb_theta_d(params_, theta, td, dtd);
  const double s = td / rho;
  uv.x() = params_.fx * s * X + params_.cx;
  uv.y() = params_.fy * s * Y + params_.cy;
  if (d_uv_d_p != nullptr) {
    const double n2 = rho2 + Z * Z;
    const double dtheta_drho = Z / n2;
    const double dtheta_dz = -rho / n2;
    const double ds_drho = (dtd * dtheta_drho * rho - td) / rho2;
    const double ds_dx = ds_drho * X / rho;
    const double ds_dy = ds_drho * Y / rho;
    const double ds_dz = dtd * dtheta_dz / rho;
    *d_uv_d_p << params_.fx * (s + X * ds_dx), params_.fx * X * ds_dy, params_.fx * X * ds_dz,
        params_.fy * Y * ds_dx, params_.fy * (s + Y * ds_dy), params_.fy * Y * ds_dz;
  }
  return Status::kOk;
}

Status KannalaBrandt::unproject(const Eigen::Vector2d& uv, Eigen::Vector3d& bearing) const noexcept {
  if (!uv.allFinite()) return Status::kInvalidInput;
  const double mx = (uv.x() - params_.cx) / params_.fx;
  const double my = (uv.y() - params_.cy) / params_.fy;
  const double theta_d = std::sqrt(mx * mx + my * my);
  if (theta_d < 1e-15) {
    bearing = Eigen::Vector3d(mx, my, 1.0).normalized();
    return Status::kOk;
  }
  double td_max = 0.0;
  double unused = 0.0;
  kb_theta_d(params_, max_theta_, td_max, unused);
  if (!(theta_d < td_max)) return Status::kOutOfRange;
  // Newton on θd(θ) = θd from θ = θd; θd(θ) is increasing on [0, max_theta_], so the root is unique there.
  double theta = theta_d;
  const double tolerance = kResidualTolerance * (1.0 + theta_d);
  for (int i = 0; i < kMaxUnprojectIterations; ++i) {
    double td = 0.0;
    double dtd = 0.0;
    kb_theta_d(params_, theta, td, dtd);
    const double residual = td - theta_d;
    if (std::abs(residual) <= tolerance) {
      if (!(theta < max_theta_)) return Status::kOutOfRange;
      const double scale = std::sin(theta) / theta_d;
      bearing = Eigen::Vector3d(scale * mx, scale * my, std::cos(theta));
      return Status::kOk;
    }
    if (!(dtd > 1e-12)) return Status::kNumerical;
    theta -= residual / dtd;
    if (!std::isfinite(theta)) return Status::kNumerical;
    theta = std::clamp(theta, 0.0, max_theta_);
  }
  return Status::kNumerical;
}

// ---------------------------------------------------------------------------------------------------------------
// Unified omnidirectional (Mei).

UnifiedOmni::UnifiedOmni(const LensParams& params) noexcept : params_(params) {
  const double r = radial_monotonic_limit(params.distortion[0], params.distortion[1], 0.0, 20.0);
  max_r2_ = r * r;
  // r(θ) = sinθ/(cosθ+ξ) increases while 1+ξcosθ > 0 and cosθ+ξ > 0 (Mei & Rives 2007, Sec. III).
  min_zs_ = params.xi > 1.0 ? -1.0 / params.xi : -params.xi;
}

Status UnifiedOmni::validate(const LensParams& params) noexcept {
  return params.kind == LensKind::kUnifiedOmni && finite_params(params) && params.xi >= 0.0 ? Status::kOk
                                                                                            : Status::kConfig;
}

Status UnifiedOmni::project(const Eigen::Vector3d& p_c, Eigen::Vector2d& uv, Jacobian23* d_uv_d_p) const noexcept {
  if (!finite3(p_c)) return Status::kInvalidInput;
  const double n = p_c.norm();
  if (!(n > 0.0)) return Status::kOutOfRange;
  const double xi = params_.xi;
  if (!(p_c.z() > min_zs_ * n + 1e-12 * n)) return Status::kOutOfRange;
  const double denom = p_c.z() + xi * n;
  const double x = p_c.x() / denom;
  const double y = p_c.y() / denom;
  if (!(x * x + y * y < max_r2_)) return Status::kOutOfRange;
  double xd = 0.0;
  double yd = 0.0;
  Eigen::Matrix2d jd;
  distort(radtan_of(params_, false), x, y, xd, yd, d_uv_d_p != nullptr ? &jd : nullptr);
  uv.x() = params_.fx * xd + params_.skew * yd + params_.cx;
  uv.y() = params_.fy * yd + params_.cy;
  if (d_uv_d_p != nullptr) {
    const Eigen::RowVector3d d_denom(xi * p_c.x() / n, xi * p_c.y() / n, 1.0 + xi * p_c.z() / n);
    Jacobian23 d_xy_d_p;
    d_xy_d_p.row(0) = (Eigen::RowVector3d(1.0, 0.0, 0.0) - x * d_denom) / denom;
    d_xy_d_p.row(1) = (Eigen::RowVector3d(0.0, 1.0, 0.0) - y * d_denom) / denom;
    Eigen::Matrix2d k;
    k << params_.fx, params_.skew, 0.0, params_.fy;
    const Eigen::Matrix2d k_jd = k * jd;
    d_uv_d_p->noalias() = k_jd * d_xy_d_p;
  }
  return Status::kOk;
}

Status UnifiedOmni::unproject(const Eigen::Vector2d& uv, Eigen::Vector3d& bearing) const noexcept {
  if (!uv.allFinite()) return Status::kInvalidInput;
  const double yd = (uv.y() - params_.cy) / params_.fy;
  const double xd = (uv.x() - params_.cx - params_.skew * yd) / params_.fx;
  double x = 0.0;
  double y = 0.0;
  const Status s = undistort(radtan_of(params_, false), xd, yd, x, y);
  if (!ok(s)) return s;
  const double r2 = x * x + y * y;
  if (!(r2 < max_r2_)) return Status::kOutOfRange;
  // Lift to the unit sphere (Mei & Rives 2007, Eq. 4): the inverse of the shifted central projection.
  const double xi = params_.xi;
  const double disc = 1.0 + (1.0 - xi * xi) * r2;
  if (!(disc >= 0.0)) return Status::kOutOfRange;
  const double factor = (xi + std::sqrt(disc)) / (1.0 + r2);
  bearing = Eigen::Vector3d(factor * x, factor * y, factor - xi);
  if (!(bearing.z() > min_zs_)) return Status::kOutOfRange;
  return Status::kOk;
}

// ---------------------------------------------------------------------------------------------------------------
// Factory.

const LensModel* LensStorage::get() const noexcept {
  if (const auto* m = std::get_if<PinholeRadTan>(&model_)) return m;
  if (const auto* m = std::get_if<KannalaBrandt>(&model_)) return m;
  if (const auto* m = std::get_if<UnifiedOmni>(&model_)) return m;
  return nullptr;
}

Status make_lens(const LensParams& params, LensStorage& out) noexcept {
  switch (params.kind) {
    case LensKind::kPinholeRadTan:
    case LensKind::kPinholeRadialPixel:
      if (!ok(PinholeRadTan::validate(params))) return Status::kConfig;
      out.model_.emplace<PinholeRadTan>(params);
      return Status::kOk;
    case LensKind::kKannalaBrandt:
      if (!ok(KannalaBrandt::validate(params))) return Status::kConfig;
      out.model_.emplace<KannalaBrandt>(params);
      return Status::kOk;
    case LensKind::kUnifiedOmni:
      if (!ok(UnifiedOmni::validate(params))) return Status::kConfig;
      out.model_.emplace<UnifiedOmni>(params);
      return Status::kOk;
  }
  return Status::kConfig;
}

}  // namespace cairn::vision
