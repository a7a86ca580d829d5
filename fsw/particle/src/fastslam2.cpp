// FastSLAM 2.0: storage, prediction, the scan loop over particles, weights and resampling (see the header).
#include "cairn/particle/fastslam2.hpp"

#include <cmath>
#include <new>

#include "fastslam2_scan.hpp"

namespace cairn::particle {
namespace {

bool finite_observation(const Observation& o, int rows, int descriptor_dim) noexcept {
  if (!o.descriptor.empty()) {
    if (static_cast<int>(o.descriptor.size()) != descriptor_dim) return false;
    for (const float v : o.descriptor) {
      if (!std::isfinite(v)) return false;
    }
  }
  return std::isfinite(o.z.range) && o.z.range > 0.0 && std::isfinite(o.z.bearing) && std::isfinite(o.z.elevation) &&
         o.r.topLeftCorner(rows, rows).allFinite() && o.key >= 0;
}

// Where the descriptor model of slot j of particle i starts, in a block of `capacity` slots per particle.
std::size_t model_offset(int dim, int capacity, int i, int j) noexcept {
  return (static_cast<std::size_t>(i) * static_cast<std::size_t>(capacity) + static_cast<std::size_t>(j)) *
         static_cast<std::size_t>(descriptor_stride(dim));
}

void copy_models(const float* from, float* to, std::size_t count, std::size_t stride) noexcept {
  for (std::size_t k = 0; k < count * stride; ++k) to[k] = from[k];
}

}  // namespace

Status FastSlam2::init(const FastSlamConfig& config, const PoseVector& x0, const PoseMatrix& p0, int pose_dim) {
  const bool valid = config.particles >= 1 && config.particles <= kMaxParticles && config.landmark_capacity >= 1 &&
                     config.landmark_capacity <= kMaxParticleLandmarks && config.candidate_capacity >= 0 &&
                     config.candidate_capacity <= kMaxCandidates && pose_dim >= kPlanarPoseDim &&
                     pose_dim <= kMaxPoseDim && config.gate_chi2 > 0.0 && config.nz_min >= 0 &&
                     config.resample_threshold >= 0.0 && x0.allFinite() && p0.allFinite() && config.p_visible >= 0.0 &&
                     config.p_visible < 1.0 && config.descriptors.dim >= 0 &&
                     config.descriptors.dim <= kMaxDescriptorDim && config.descriptors.variance_floor > 0.0 &&
                     config.detection.bins >= 0 && config.detection.bins <= kDetectionProfileBins &&
                     (config.detection.bins == 0 || config.detection.bin_m > 0.0);
  if (!valid) return Status::kConfig;
  config_ = config;
  pose_dim_ = pose_dim;
  const std::size_t m = static_cast<std::size_t>(config.particles);
  const std::size_t nl = m * static_cast<std::size_t>(config.landmark_capacity);
  const std::size_t nc = m * static_cast<std::size_t>(config.candidate_capacity > 0 ? config.candidate_capacity : 1);
  particles_.reset(new (std::nothrow) Particle[m]);
  spare_particles_.reset(new (std::nothrow) Particle[m]);
  landmarks_.reset(new (std::nothrow) ParticleLandmark[nl]);
  spare_landmarks_.reset(new (std::nothrow) ParticleLandmark[nl]);
  candidates_.reset(new (std::nothrow) Candidate[nc]);
  spare_candidates_.reset(new (std::nothrow) Candidate[nc]);
  log_weights_.reset(new (std::nothrow) double[m]);
  ancestors_.reset(new (std::nothrow) int[m]);
  bool models_ok = true;
  if (config.descriptors.dim > 0) {
    const std::size_t stride = static_cast<std::size_t>(descriptor_stride(config.descriptors.dim));
    landmark_descriptors_.reset(new (std::nothrow) float[nl * stride]());
    spare_landmark_descriptors_.reset(new (std::nothrow) float[nl * stride]());
    candidate_descriptors_.reset(new (std::nothrow) float[nc * stride]());
    spare_candidate_descriptors_.reset(new (std::nothrow) float[nc * stride]());
    models_ok = landmark_descriptors_ && spare_landmark_descriptors_ && candidate_descriptors_ &&
                spare_candidate_descriptors_;
  } else {
    landmark_descriptors_.reset();
    spare_landmark_descriptors_.reset();
    candidate_descriptors_.reset();
    spare_candidate_descriptors_.reset();
  }
  if (!particles_ || !spare_particles_ || !landmarks_ || !spare_landmarks_ || !candidates_ || !spare_candidates_ ||
      !log_weights_ || !ancestors_ || !models_ok) {
    particles_.reset();
    return Status::kFull;
  }
  PoseMatrix p = PoseMatrix::Zero();
  p.topLeftCorner(pose_dim, pose_dim) = p0.topLeftCorner(pose_dim, pose_dim);
  PoseVector x = PoseVector::Zero();
  x.head(pose_dim) = x0.head(pose_dim);
  for (std::size_t i = 0; i < m; ++i) {
    particles_[i] = Particle{};
    particles_[i].pose = x;
    particles_[i].motion_cov = 0.5 * (p + p.transpose());
    particles_[i].log_weight = -std::log(static_cast<double>(m));
  }
  normal_ = NormalSource(config.seed);
  health_ = FastSlamHealth{};
  health_.last_effective_sample_size = static_cast<double>(m);
  return Status::kOk;
}

ParticleLandmark* FastSlam2::landmark_block(int i) noexcept {
  return landmarks_.get() + static_cast<std::size_t>(i) * static_cast<std::size_t>(config_.landmark_capacity);
}

Candidate* FastSlam2::candidate_block(int i) noexcept {
  return candidates_.get() + static_cast<std::size_t>(i) * static_cast<std::size_t>(config_.candidate_capacity);
}

float* FastSlam2::landmark_descriptor_block(int i) noexcept {
  if (!landmark_descriptors_) return nullptr;
  return landmark_descriptors_.get() + model_offset(config_.descriptors.dim, config_.landmark_capacity, i, 0);
}

float* FastSlam2::candidate_descriptor_block(int i) noexcept {
  if (!candidate_descriptors_) return nullptr;
  return candidate_descriptors_.get() + model_offset(config_.descriptors.dim, config_.candidate_capacity, i, 0);
}

std::span<const float> FastSlam2::landmark_descriptor(int i, int j) const noexcept {
  if (!landmark_descriptors_) return {};
  return {landmark_descriptors_.get() + model_offset(config_.descriptors.dim, config_.landmark_capacity, i, j),
          static_cast<std::size_t>(descriptor_stride(config_.descriptors.dim))};
}

std::span<const float> FastSlam2::candidate_descriptor(int i, int k) const noexcept {
  if (!candidate_descriptors_) return {};
  return {candidate_descriptors_.get() + model_offset(config_.descriptors.dim, config_.candidate_capacity, i, k),
          static_cast<std::size_t>(descriptor_stride(config_.descriptors.dim))};
}

std::span<const ParticleLandmark> FastSlam2::landmarks(int i) const noexcept {
  const std::size_t off = static_cast<std::size_t>(i) * static_cast<std::size_t>(config_.landmark_capacity);
  return {landmarks_.get() + off, static_cast<std::size_t>(particles_[static_cast<std::size_t>(i)].landmarks)};
}

std::span<const Candidate> FastSlam2::candidates(int i) const noexcept {
  const std::size_t off = static_cast<std::size_t>(i) * static_cast<std::size_t>(config_.candidate_capacity);
  return {candidates_.get() + off, static_cast<std::size_t>(particles_[static_cast<std::size_t>(i)].candidates)};
}

Status FastSlam2::predict(const estimation::MotionModel& model, const estimation::MotionInput& input,
                          double dt) noexcept {
  if (!initialized()) return Status::kInvalidInput;
  if (pose_dim_for_robot_dim(model.robot_dim()) != pose_dim_) {
    ++health_.rejected_inputs;
    return Status::kInvalidInput;
  }
  // Every particle must accept the step, or none moves: check on the first, which fails exactly when the
  // input or dt is bad (the models' only failure modes), then apply to all.
  MinimalPrediction pred;
  for (int i = 0; i < config_.particles; ++i) {
    Particle& p = particles_[static_cast<std::size_t>(i)];
    const Status st = predict_minimal(model, input, dt, p.pose, pose_dim_, pred);
    if (!ok(st)) {
      ++health_.rejected_inputs;
      return i == 0 ? st : Status::kNumerical;
    }
    p.pose = pred.x;
    p.motion_cov = pred.f * p.motion_cov * pred.f.transpose() + pred.q;
    p.motion_cov = (0.5 * (p.motion_cov + p.motion_cov.transpose())).eval();
  }
  ++health_.predictions;
  return Status::kOk;
}

Status FastSlam2::update(std::span<const Observation> scan) noexcept {
  if (!initialized()) return Status::kInvalidInput;
  const int rows = estimation::range_bearing_rows(config_.sensor);
  std::array<Observation, kMaxScanObservations> used{};
  std::size_t n = 0;
  for (const Observation& o : scan) {
    if (n == used.size()) break;  // bounded work per scan
    if (!finite_observation(o, rows, config_.descriptors.dim)) {
      ++health_.rejected_inputs;
      continue;
    }
    used[n++] = o;
  }
  health_.observations += n;
  ++health_.scans;
  if (n == 0) return Status::kOk;
  const std::span<const Observation> obs(used.data(), n);
  const detail::ScanContext context{config_, pose_dim_, normal_, health_};
  for (int i = 0; i < config_.particles; ++i) {
    detail::ParticleRef ref{particles_[static_cast<std::size_t>(i)], landmark_block(i), candidate_block(i),
                            landmark_descriptor_block(i), candidate_descriptor_block(i)};
    if (rows == 2) {
      detail::update_particle<2>(context, ref, obs);
    } else {
      detail::update_particle<3>(context, ref, obs);
    }
  }
  const std::span<double> w(log_weights_.get(), static_cast<std::size_t>(config_.particles));
  for (int i = 0; i < config_.particles; ++i) w[static_cast<std::size_t>(i)] = particles_[static_cast<std::size_t>(i)].log_weight;
  (void)normalise_log_weights(w);
  for (int i = 0; i < config_.particles; ++i) particles_[static_cast<std::size_t>(i)].log_weight = w[static_cast<std::size_t>(i)];
  health_.last_effective_sample_size = particle::effective_sample_size(w);
  if (health_.last_effective_sample_size < config_.resample_threshold * static_cast<double>(config_.particles)) {
    resample();
  }
  return Status::kOk;
}

void FastSlam2::resample() noexcept {
  const std::size_t m = static_cast<std::size_t>(config_.particles);
  const std::span<int> ancestors(ancestors_.get(), m);
  systematic_resample(std::span<const double>(log_weights_.get(), m), normal_.uniform(), ancestors);
  const std::size_t cap_l = static_cast<std::size_t>(config_.landmark_capacity);
  const std::size_t cap_c = static_cast<std::size_t>(config_.candidate_capacity);
  const double uniform = -std::log(static_cast<double>(m));
  for (std::size_t k = 0; k < m; ++k) {
    const std::size_t a = static_cast<std::size_t>(ancestors[k]);
    const Particle& src = particles_[a];
    Particle& dst = spare_particles_[k];
    dst = src;
    dst.log_weight = uniform;
    for (int j = 0; j < src.landmarks; ++j) {
      spare_landmarks_[k * cap_l + static_cast<std::size_t>(j)] = landmarks_[a * cap_l + static_cast<std::size_t>(j)];
    }
    for (int j = 0; j < src.candidates; ++j) {
      spare_candidates_[k * cap_c + static_cast<std::size_t>(j)] = candidates_[a * cap_c + static_cast<std::size_t>(j)];
    }
    if (landmark_descriptors_) {
      const std::size_t stride = static_cast<std::size_t>(descriptor_stride(config_.descriptors.dim));
      copy_models(landmark_descriptors_.get() + a * cap_l * stride, spare_landmark_descriptors_.get() + k * cap_l * stride,
                  static_cast<std::size_t>(src.landmarks), stride);
      copy_models(candidate_descriptors_.get() + a * cap_c * stride,
                  spare_candidate_descriptors_.get() + k * cap_c * stride, static_cast<std::size_t>(src.candidates),
                  stride);
    }
  }
  particles_.swap(spare_particles_);
  landmarks_.swap(spare_landmarks_);
  candidates_.swap(spare_candidates_);
  landmark_descriptors_.swap(spare_landmark_descriptors_);
  candidate_descriptors_.swap(spare_candidate_descriptors_);
  ++health_.resamples;
}

PoseVector FastSlam2::mean_pose() const noexcept {
  PoseVector mean = PoseVector::Zero();
  double s = 0.0, c = 0.0;
  for (int i = 0; i < config_.particles; ++i) {
    const Particle& p = particles_[static_cast<std::size_t>(i)];
    const double w = std::exp(p.log_weight);
    mean += w * p.pose;
    s += w * std::sin(p.pose(kYaw));
    c += w * std::cos(p.pose(kYaw));
  }
  mean(kYaw) = std::atan2(s, c);
  return mean;
}

PoseMatrix FastSlam2::pose_covariance() const noexcept {
  const PoseVector mean = mean_pose();
  PoseMatrix cov = PoseMatrix::Zero();
  for (int i = 0; i < config_.particles; ++i) {
    const Particle& p = particles_[static_cast<std::size_t>(i)];
    const double w = std::exp(p.log_weight);
    PoseVector d = p.pose - mean;
    d(kYaw) = estimation::wrap_angle(d(kYaw));
    cov += w * (d * d.transpose() + p.motion_cov);
  }
  return cov;
}

int FastSlam2::best_particle() const noexcept {
  int best = 0;
  for (int i = 1; i < config_.particles; ++i) {
    if (particles_[static_cast<std::size_t>(i)].log_weight > particles_[static_cast<std::size_t>(best)].log_weight) {
      best = i;
    }
  }
  return best;
}

double FastSlam2::effective_sample_size() const noexcept { return health_.last_effective_sample_size; }

}  // namespace cairn::particle
