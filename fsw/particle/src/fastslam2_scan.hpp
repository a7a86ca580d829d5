#pragma once
// One scan of one particle (fastslam2.hpp, steps 1-5), for R = 2 (planar range-bearing) or 3 (with elevation)
// measurement rows. Everything lives on the stack in arrays bounded by kMaxScanObservations and the capacities.
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <span>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "cairn/particle/fastslam2.hpp"

namespace cairn::particle::detail {

namespace est = cairn::estimation;

template <int R>
using Vec = Eigen::Matrix<double, R, 1>;
template <int R>
using Mat = Eigen::Matrix<double, R, R>;

inline constexpr double kMinusInf = -std::numeric_limits<double>::infinity();

struct ParticleRef {
  Particle& particle;
  ParticleLandmark* landmarks;  // config.landmark_capacity entries
  Candidate* candidates;        // config.candidate_capacity entries
  // Descriptor models (descriptor_model.hpp), one per landmark (candidate) slot; null without descriptors.
  float* landmark_models = nullptr;
  float* candidate_models = nullptr;
};

// The descriptor model of a slot (empty span without descriptors).
inline std::span<float> model_of(const FastSlamConfig& cf, float* block, int slot) noexcept {
  if (block == nullptr) return {};
  const std::size_t stride = static_cast<std::size_t>(descriptor_stride(cf.descriptors.dim));
  return {block + static_cast<std::size_t>(slot) * stride, stride};
}

inline void move_model(const FastSlamConfig& cf, const float* from_block, int from, float* to_block, int to) noexcept {
  if (from_block == nullptr || to_block == nullptr) return;
  const std::size_t stride = static_cast<std::size_t>(descriptor_stride(cf.descriptors.dim));
  const float* src = from_block + static_cast<std::size_t>(from) * stride;
  float* dst = to_block + static_cast<std::size_t>(to) * stride;
  for (std::size_t k = 0; k < stride; ++k) dst[k] = src[k];
}

// Whether detection o is matched by appearance: the filter keeps models and o carries a descriptor.
inline bool described(const FastSlamConfig& cf, const Observation& o) noexcept {
  return cf.descriptors.dim > 0 && static_cast<int>(o.descriptor.size()) == cf.descriptors.dim;
}

struct ScanContext {
  const FastSlamConfig& config;
  int pose_dim;
  NormalSource& normal;
  FastSlamHealth& health;
};

// What step 1 decided for a detection.
enum class MatchState : std::uint8_t { kAssociated, kNewKeyed, kLevelTwo, kDropped };

struct Match {
  MatchState state = MatchState::kDropped;
  int landmark = -1;      // associated: the landmark; otherwise the nearest one in d² (or −1)
  double score = 0.0;     // the ML score: log p_ij (unkeyed) or −d²/2 (keyed)
  double r_scale = 1.0;   // the Huber scaling of R
  bool conflict = false;  // dropped because another detection of the scan took its landmark
  // A keyed detection outside the gate still weights the particle, by the likelihood at the gate's edge: the
  // robust (flat-tailed) likelihood of a known association, so that a particle far from the detection is not
  // favoured over one that explains it. 0 when it does not apply.
  double log_floor = 0.0;
};

template <int R>
struct Linearisation {
  Vec<R> zhat;
  Eigen::Matrix<double, R, kMaxPoseDim> hx;
  Eigen::Matrix<double, R, 3> hm;
};

template <int R>
bool linearise(const est::RangeBearingSensor& sensor, const PoseVector& s, const Eigen::Vector3d& l,
               Linearisation<R>& out) noexcept {
  Eigen::Vector3d z;
  PoseJacobian hp;
  Eigen::Matrix3d hl;
  if (!observe_minimal(sensor, s, l, z, &hp, &hl)) return false;
  out.zhat = z.template head<R>();
  out.hx = hp.template topRows<R>();
  out.hm = hl.template topRows<R>();
  return true;
}

template <int R>
Vec<R> measured(const Observation& o) noexcept {
  Vec<R> z;
  z(0) = o.z.range;
  z(1) = o.z.bearing;
  if constexpr (R == 3) z(2) = o.z.elevation;
  return z;
}

template <int R>
Vec<R> residual(const Vec<R>& z, const Vec<R>& zhat) noexcept {
  Vec<R> v = z - zhat;
  v(1) = est::wrap_angle(v(1));
  return v;
}

// log N(ν; 0, S) and the squared Mahalanobis distance; −∞ when S is not positive definite.
template <int R>
double log_gaussian(const Vec<R>& nu, const Mat<R>& s, double& d2) noexcept {
  const Eigen::LLT<Mat<R>> llt(s);
  d2 = std::numeric_limits<double>::infinity();
  if (llt.info() != Eigen::Success) return kMinusInf;
  d2 = nu.dot(llt.solve(nu));
  double log_det = 0.0;
  for (int k = 0; k < R; ++k) log_det += 2.0 * std::log(llt.matrixL()(k, k));
  return -0.5 * (d2 + log_det + R * std::log(2.0 * std::numbers::pi));
}

template <int R>
Mat<R> noise_of(const Observation& o, double scale) noexcept {
  return o.r.template topLeftCorner<R, R>() * scale;
}

inline int find_key(const ParticleLandmark* l, int n, std::int64_t key) noexcept {
  for (int j = 0; j < n; ++j) {
    if (l[j].key == key) return j;
  }
  return -1;
}

// Step 1 for a keyed detection: the landmark of its key, gated (or Huber-scaled) on the marginal innovation.
template <int R>
Match associate_keyed(const ScanContext& c, const ParticleRef& p, const Observation& o) noexcept {
  Match m;
  const int j = find_key(p.landmarks, p.particle.landmarks, o.key);
  if (j < 0) {
    m.state = MatchState::kNewKeyed;
    return m;
  }
  m.landmark = j;
  Linearisation<R> lin;
  if (!linearise<R>(c.config.sensor, p.particle.pose, p.landmarks[j].mean, lin)) return m;
  const Mat<R> prior = lin.hx * p.particle.motion_cov * lin.hx.transpose() +
                       lin.hm * p.landmarks[j].cov * lin.hm.transpose();
  const Mat<R> s = prior + noise_of<R>(o, 1.0);
  double d2 = 0.0;
  (void)log_gaussian<R>(residual<R>(measured<R>(o), lin.zhat), s, d2);
  if (!std::isfinite(d2)) return m;
  const FastSlamConfig& cf = c.config;
  const bool huber = cf.huber_chi2 > 0.0;
  const double edge = huber ? cf.huber_reject_chi2 : cf.gate_chi2;
  if (d2 > edge) {
    // The likelihood at the edge: −½ d²_edge − ½ log|2π S_edge| (with Huber, R scaled as at the edge).
    const Mat<R> s_edge = huber ? Mat<R>(prior + noise_of<R>(o, cf.huber_reject_chi2 / cf.huber_chi2)) : s;
    Vec<R> unit = Vec<R>::Zero();
    double d2_unit = 0.0;
    const double log_norm = log_gaussian<R>(unit, s_edge, d2_unit);
    m.log_floor = log_norm - 0.5 * (huber ? cf.huber_chi2 : cf.gate_chi2);
    return m;
  }
  if (huber && d2 > cf.huber_chi2) m.r_scale = d2 / cf.huber_chi2 * 1.0001;
  m.state = MatchState::kAssociated;
  m.score = -0.5 * d2;
  return m;
}

// Step 1 for an unkeyed detection: maximum likelihood over the gated landmarks (digest Alg. 2).
template <int R>
Match associate_unkeyed(const ScanContext& c, const ParticleRef& p, const Observation& o) noexcept {
  Match m;
  const FastSlamConfig& cf = c.config;
  const PoseVector& xhat = p.particle.pose;
  const PoseMatrix& sigma = p.particle.motion_cov;
  const Eigen::Vector2d sensor_xy = to_point_quaternion(xhat).transop(cf.sensor.eta_body_sensor.t).head<2>();
  const Vec<R> z = measured<R>(o);
  const Mat<R> rr = noise_of<R>(o, 1.0);
  double best = kMinusInf, nearest = std::numeric_limits<double>::infinity();
  int best_j = -1, nearest_j = -1;
  for (int j = 0; j < p.particle.landmarks; ++j) {
    const ParticleLandmark& l = p.landmarks[j];
    const double dist = (l.mean.head<2>() - sensor_xy).norm();
    if (std::abs(dist - o.z.range) > cf.pregate_m + cf.pregate_fraction * o.z.range) continue;
    Linearisation<R> lin;
    if (!linearise<R>(cf.sensor, xhat, l.mean, lin)) continue;
    const Mat<R> q = rr + lin.hm * l.cov * lin.hm.transpose();
    const Eigen::Matrix<double, kMaxPoseDim, R> sh = sigma * lin.hx.transpose();
    const Mat<R> s = lin.hx * sh + q;
    const Vec<R> nu = residual<R>(z, lin.zhat);
    const Eigen::LLT<Mat<R>> llt(s);
    if (llt.info() != Eigen::Success) continue;
    const Vec<R> s_nu = llt.solve(nu);
    const double d2 = nu.dot(s_nu);
    if (described(cf, o)) {
      // Seed 004 §4.2.3 inside the geometric gate (digest §4.4 item 2): the landmark whose descriptor model
      // accepts the detection with the smallest distance wins; one that rejects it is another feature, so it
      // neither matches nor keeps the detection from starting a candidate.
      bool accepted = false;
      const double dist_d =
          descriptor_distance(cf.descriptors, model_of(cf, p.landmark_models, j), o.descriptor, accepted);
      if (!accepted) continue;
      if (d2 < nearest) {
        nearest = d2;
        nearest_j = j;
      }
      if (d2 <= cf.gate_chi2 && -dist_d > best) {
        best = -dist_d;
        best_j = j;
      }
      continue;
    }
    if (d2 < nearest) {
      nearest = d2;
      nearest_j = j;
    }
    if (d2 > cf.gate_chi2) continue;
    // The pose that would explain the detection by landmark j (Alg. 2 lines 7-8, in the Kalman form
    // Σ_x H_xᵀ Q⁻¹ = Σ H_xᵀ (H_x Σ H_xᵀ + Q)⁻¹), and the likelihood of the detection from there (line 11).
    PoseVector mu_x = xhat + sh * s_nu;
    Eigen::Vector3d z_at;
    if (!observe_minimal(cf.sensor, mu_x, l.mean, z_at, nullptr, nullptr)) continue;
    double e2 = 0.0;
    const double log_p = log_gaussian<R>(residual<R>(z, z_at.head<R>()), q, e2);
    if (log_p > best) {
      best = log_p;
      best_j = j;
    }
  }
  if (best_j >= 0) {
    m.state = MatchState::kAssociated;
    m.landmark = best_j;
    m.score = best;
    return m;
  }
  m.landmark = nearest_j;
  if (!(nearest <= cf.new_landmark_chi2)) m.state = MatchState::kLevelTwo;
  return m;
}

// One detection per landmark: the best score keeps it (ties: the earlier detection), the others are dropped.
inline void resolve_conflicts(std::span<Match> matches) noexcept {
  for (std::size_t a = 0; a < matches.size(); ++a) {
    if (matches[a].state != MatchState::kAssociated) continue;
    for (std::size_t b = 0; b < matches.size(); ++b) {
      if (a == b || matches[b].state != MatchState::kAssociated || matches[b].landmark != matches[a].landmark) {
        continue;
      }
      if (matches[b].score > matches[a].score || (matches[b].score == matches[a].score && b < a)) {
        matches[a].state = MatchState::kDropped;
        matches[a].conflict = true;
        break;
      }
    }
  }
}

// The draw of step 2. Only (x, y, ψ) is drawn; an extra state (the turn-per-metre bias) stays a Gaussian of
// the particle, conditioned on the drawn pose: k | s ~ N(μ_k + Σ_ks Σ_ss⁻¹ (s − μ_s), Σ_kk − Σ_ks Σ_ss⁻¹ Σ_sk).
// Drawn too, a static parameter would keep its first draw up to its random walk and collapse with resampling;
// kept as a Gaussian, each scan's proposal refines it through its correlation with the pose.
inline void draw_pose(const ScanContext& c, const PoseVector& mu, const PoseMatrix& sig, Particle& p) noexcept {
  PoseVector x = sample_gaussian(mu, sig, kPlanarPoseDim, c.normal);
  PoseMatrix rest = PoseMatrix::Zero();
  if (c.pose_dim > kPlanarPoseDim) {
    const Eigen::Matrix3d s_ss = sig.topLeftCorner<3, 3>();
    const Eigen::Matrix<double, 1, 3> s_ks = sig.block<1, 3>(kExtra, 0);
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(s_ss + 1e-15 * Eigen::Matrix3d::Identity());
    double var = sig(kExtra, kExtra);
    if (ldlt.info() == Eigen::Success && s_ss.trace() > 0.0) {
      const Eigen::Vector3d gain = ldlt.solve(s_ks.transpose());
      x(kExtra) = mu(kExtra) + gain.dot(x.head<3>() - mu.head<3>());
      var -= s_ks.dot(gain);
    }
    rest(kExtra, kExtra) = var > 0.0 ? var : 0.0;
  }
  x(kYaw) = est::wrap_angle(x(kYaw));
  p.pose = x;
  p.motion_cov = rest;
}

// Steps 2-3: the ordered sequential fusion into the motion prior, the draw, and the log weight of the scan.
// With the motion-model proposal the particle was drawn before step 1 (Σ holds at most the extra state, which
// no detection observes): the fusion then leaves the pose alone and the weight is FastSLAM 1.0's product of
// N(ν_j; 0, H_m Σ_j H_mᵀ + R) at the drawn pose (seed 004 Eq. 3.2), and there is nothing more to draw.
template <int R>
double propose_and_draw(const ScanContext& c, ParticleRef& p, std::span<const Observation> scan,
                        std::span<const Match> matches) noexcept {
  const bool draw = c.config.proposal == Proposal::kOptimal;
  std::array<int, kMaxScanObservations> order{};
  std::array<double, kMaxScanObservations> trace{};
  int n = 0;
  for (std::size_t i = 0; i < matches.size(); ++i) {
    if (matches[i].state != MatchState::kAssociated || !p.landmarks[matches[i].landmark].type_one) continue;
    // Insertion by certainty (digest §1.2.4): smaller trace first, ties by the older (lower) landmark slot.
    const double t = p.landmarks[matches[i].landmark].cov.trace();
    int k = n++;
    while (k > 0 && (trace[static_cast<std::size_t>(k - 1)] > t ||
                     (trace[static_cast<std::size_t>(k - 1)] == t &&
                      matches[static_cast<std::size_t>(order[static_cast<std::size_t>(k - 1)])].landmark >
                          matches[i].landmark))) {
      order[static_cast<std::size_t>(k)] = order[static_cast<std::size_t>(k - 1)];
      trace[static_cast<std::size_t>(k)] = trace[static_cast<std::size_t>(k - 1)];
      --k;
    }
    order[static_cast<std::size_t>(k)] = static_cast<int>(i);
    trace[static_cast<std::size_t>(k)] = t;
  }
  PoseVector mu = p.particle.pose;
  PoseMatrix sig = p.particle.motion_cov;
  double log_w = 0.0;
  for (int k = 0; k < n; ++k) {
    const std::size_t i = static_cast<std::size_t>(order[static_cast<std::size_t>(k)]);
    const ParticleLandmark& l = p.landmarks[matches[i].landmark];
    Linearisation<R> lin;
    if (!linearise<R>(c.config.sensor, mu, l.mean, lin)) continue;
    const Mat<R> q = noise_of<R>(scan[i], matches[i].r_scale) + lin.hm * l.cov * lin.hm.transpose();
    const Eigen::Matrix<double, kMaxPoseDim, R> sh = sig * lin.hx.transpose();
    const Mat<R> s = lin.hx * sh + q;
    const Vec<R> nu = residual<R>(measured<R>(scan[i]), lin.zhat);
    double d2 = 0.0;
    const double lg = log_gaussian<R>(nu, s, d2);
    if (!std::isfinite(lg)) {
      ++c.health.numerical_failures;
      continue;
    }
    log_w += lg;
    const Eigen::LLT<Mat<R>> llt(s);
    const Eigen::Matrix<double, kMaxPoseDim, R> gain = llt.solve(sh.transpose()).transpose();
    mu.noalias() += gain * nu;
    mu(kYaw) = est::wrap_angle(mu(kYaw));
    const PoseMatrix ikh = PoseMatrix::Identity() - gain * lin.hx;
    sig = (ikh * sig * ikh.transpose() + gain * q * gain.transpose()).eval();
    sig = (0.5 * (sig + sig.transpose())).eval();
  }
  if (draw) draw_pose(c, mu, sig, p.particle);
  return log_w;
}

// Step 4: the EKF of a landmark (or a candidate) with one detection from the drawn pose.
template <int R>
bool update_point(const est::RangeBearingSensor& sensor, const PoseVector& x, const Observation& o, double r_scale,
                  Eigen::Vector3d& mean, Eigen::Matrix3d& cov) noexcept {
  Linearisation<R> lin;
  if (!linearise<R>(sensor, x, mean, lin)) return false;
  const Mat<R> rr = noise_of<R>(o, r_scale);
  const Eigen::Matrix<double, 3, R> ph = cov * lin.hm.transpose();
  const Mat<R> q = lin.hm * ph + rr;
  const Eigen::LLT<Mat<R>> llt(q);
  if (llt.info() != Eigen::Success) return false;
  const Eigen::Matrix<double, 3, R> gain = llt.solve(ph.transpose()).transpose();
  mean.noalias() += gain * residual<R>(measured<R>(o), lin.zhat);
  const Eigen::Matrix3d ikh = Eigen::Matrix3d::Identity() - gain * lin.hm;
  cov = (ikh * cov * ikh.transpose() + gain * rr * gain.transpose()).eval();
  cov = (0.5 * (cov + cov.transpose())).eval();
  return mean.allFinite() && cov.allFinite();
}

// A point initialised from one detection at the drawn pose: l = g(x, z), Σ = G_z R G_zᵀ (+ σ_h² planar).
template <int R>
bool init_point(const est::RangeBearingSensor& sensor, const PoseVector& x, const Observation& o,
                Eigen::Vector3d& mean, Eigen::Matrix3d& cov) noexcept {
  Eigen::Matrix3d g;
  if (!landmark_from_observation(sensor, x, o.z, mean, &g)) return false;
  Eigen::Matrix3d rr = Eigen::Matrix3d::Zero();
  rr.topLeftCorner<R, R>() = o.r.topLeftCorner<R, R>();
  cov = g * rr * g.transpose();
  if (sensor.planar) cov(2, 2) += sensor.height_sigma * sensor.height_sigma;
  cov = (0.5 * (cov + cov.transpose())).eval();
  return mean.allFinite() && cov.allFinite();
}

// How much a landmark not seen from x counts as missed: p_d(range) of the detection profile, or 1 inside the
// window (visible_max_range) without one; 0 outside the half angle.
inline double miss_weight(const FastSlamConfig& cf, const PoseVector& x, const Eigen::Vector3d& l) noexcept {
  Eigen::Vector3d z;
  if (!observe_minimal(cf.sensor, x, l, z, nullptr, nullptr)) return 0.0;
  if (std::abs(z(1)) > cf.visible_half_angle) return 0.0;
  if (cf.detection.bins > 0) return detection_probability(cf.detection, z(0));
  return z(0) <= cf.visible_max_range ? 1.0 : 0.0;
}

// Step 5 for unkeyed leftovers: the candidate pool (digest §1.2.6). Returns the log weight of the leftovers.
template <int R>
double manage_candidates(const ScanContext& c, ParticleRef& p, std::span<const Observation> scan,
                         std::span<const Match> matches) noexcept;

// Step 4's counters for the landmarks that were not seen, then the deletions. `seen` has one flag per landmark.
template <int R>
double visibility_and_deletion(const ScanContext& c, ParticleRef& p, std::span<const bool> seen) noexcept;

template <int R>
void update_particle(const ScanContext& c, ParticleRef p, std::span<const Observation> scan) noexcept;

}  // namespace cairn::particle::detail
