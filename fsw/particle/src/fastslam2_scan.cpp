// One scan of one particle: the steps after the draw and their order (fastslam2.hpp, fastslam2_scan.hpp).
#include "fastslam2_scan.hpp"

namespace cairn::particle::detail {
namespace {

// log p0: the likelihood of a detection at the gate's edge under its own noise, the weight of a detection that
// starts or feeds a candidate (so that "not in the map" is as likely as a match at the gate).
template <int R>
double log_new_point(const FastSlamConfig& cf, const Observation& o) noexcept {
  const Mat<R> rr = noise_of<R>(o, 1.0);
  const Eigen::LLT<Mat<R>> llt(rr);
  if (llt.info() != Eigen::Success) return kMinusInf;
  double log_det = 0.0;
  for (int k = 0; k < R; ++k) log_det += 2.0 * std::log(llt.matrixL()(k, k));
  return -0.5 * (cf.gate_chi2 + log_det + R * std::log(2.0 * std::numbers::pi));
}

template <int R>
double candidate_distance(const FastSlamConfig& cf, const PoseVector& x, const Candidate& cand,
                          const Observation& o) noexcept {
  Linearisation<R> lin;
  if (!linearise<R>(cf.sensor, x, cand.mean, lin)) return std::numeric_limits<double>::infinity();
  const Mat<R> s = lin.hm * cand.cov * lin.hm.transpose() + noise_of<R>(o, 1.0);
  double d2 = 0.0;
  (void)log_gaussian<R>(residual<R>(measured<R>(o), lin.zhat), s, d2);
  return d2;
}

bool append_landmark(const ScanContext& c, ParticleRef& p, const ParticleLandmark& l) noexcept {
  if (p.particle.landmarks >= c.config.landmark_capacity) {
    ++c.health.capacity_full;
    return false;
  }
  p.landmarks[p.particle.landmarks++] = l;
  return true;
}

}  // namespace

template <int R>
double manage_candidates(const ScanContext& c, ParticleRef& p, std::span<const Observation> scan,
                         std::span<const Match> matches) noexcept {
  const FastSlamConfig& cf = c.config;
  const PoseVector& x = p.particle.pose;
  std::array<bool, kMaxCandidates> measured_now{};
  std::array<bool, kMaxCandidates> gone{};
  const int existing = p.particle.candidates;
  double log_w = 0.0;
  for (std::size_t i = 0; i < matches.size(); ++i) {
    if (matches[i].state != MatchState::kLevelTwo) continue;
    const Observation& o = scan[i];
    log_w += log_new_point<R>(cf, o);
    double best = std::numeric_limits<double>::infinity();
    int best_c = -1;
    for (int k = 0; k < existing; ++k) {
      if (measured_now[static_cast<std::size_t>(k)]) continue;  // one measurement per candidate and scan
      // Tracking (seed 004 §4.2.4): a described candidate is the same feature only if its descriptor agrees.
      if (described(cf, o)) {
        bool accepted = false;
        (void)descriptor_distance(cf.descriptors, model_of(cf, p.candidate_models, k), o.descriptor, accepted);
        if (!accepted) continue;
      }
      const double d2 = candidate_distance<R>(cf, x, p.candidates[k], o);
      if (d2 < best) {
        best = d2;
        best_c = k;
      }
    }
    if (best_c >= 0 && best <= cf.gate_chi2) {
      Candidate& cand = p.candidates[best_c];
      measured_now[static_cast<std::size_t>(best_c)] = true;
      if (!update_point<R>(cf.sensor, x, o, 1.0, cand.mean, cand.cov)) {
        ++c.health.numerical_failures;
        continue;
      }
      if (described(cf, o)) descriptor_add(model_of(cf, p.candidate_models, best_c), o.descriptor);
      ++cand.measurements;
      ++cand.counter;
      cand.misses = 0;
      cand.closest_range = std::min(cand.closest_range, o.z.range);
      // Promotion at a scan that measured it, with more than NZ_min measurements, each inside the gate.
      if (cand.measurements > cf.nz_min) {
        ParticleLandmark l;
        l.mean = cand.mean;
        l.cov = cand.cov;
        l.key = 0;
        l.visibility = static_cast<double>(cand.measurements);
        l.hits = static_cast<std::uint32_t>(cand.measurements);
        l.closest_range = cand.closest_range;
        l.type_one = cand.closest_range < cf.d_min;
        if (append_landmark(c, p, l)) {
          move_model(cf, p.candidate_models, best_c, p.landmark_models, p.particle.landmarks - 1);
          ++c.health.promoted;
          gone[static_cast<std::size_t>(best_c)] = true;
        }
      }
      continue;
    }
    if (p.particle.candidates >= cf.candidate_capacity) {
      ++c.health.capacity_full;
      continue;
    }
    Candidate& fresh = p.candidates[p.particle.candidates];
    if (!init_point<R>(cf.sensor, x, o, fresh.mean, fresh.cov)) continue;
    const std::span<float> model = model_of(cf, p.candidate_models, p.particle.candidates);
    if (!model.empty()) model[0] = 0.0F;
    if (described(cf, o)) descriptor_start(model, o.descriptor);
    fresh.measurements = 1;
    fresh.counter = 1;
    fresh.misses = 0;
    fresh.closest_range = o.z.range;
    measured_now[static_cast<std::size_t>(p.particle.candidates)] = true;
    ++p.particle.candidates;
    ++c.health.candidates_created;
  }
  // Candidates without a measurement decay by their consecutive misses: 1, 2, 3, … (digest §1.2.6).
  int kept = 0;
  for (int k = 0; k < p.particle.candidates; ++k) {
    Candidate& cand = p.candidates[k];
    if (!measured_now[static_cast<std::size_t>(k)]) {
      ++cand.misses;
      cand.counter -= cand.misses;
      if (cand.counter <= 0) {
        gone[static_cast<std::size_t>(k)] = true;
        ++c.health.candidates_deleted;
      }
    }
    if (gone[static_cast<std::size_t>(k)]) continue;
    if (kept != k) {
      p.candidates[kept] = cand;
      move_model(cf, p.candidate_models, k, p.candidate_models, kept);
    }
    ++kept;
  }
  p.particle.candidates = kept;
  return log_w;
}

template <int R>
double visibility_and_deletion(const ScanContext& c, ParticleRef& p, std::span<const bool> seen) noexcept {
  const FastSlamConfig& cf = c.config;
  const bool negative_information = cf.p_visible > 0.0 && cf.p_visible < 1.0;
  double log_w = 0.0;
  int kept = 0;
  for (int j = 0; j < p.particle.landmarks; ++j) {
    ParticleLandmark& l = p.landmarks[j];
    bool remove = false;
    const double miss = seen[static_cast<std::size_t>(j)] ? 0.0 : miss_weight(cf, p.particle.pose, l.mean);
    if (miss > 0.0) {
      // Not seen where it would be detected with probability p_v · p_d: w_j = 1 − p_v · p_d (Alg. 4 line 21).
      if (l.type_one && negative_information) log_w += std::log(1.0 - cf.p_visible * miss);
      // Keyed landmarks are identified by their key and stay; the others go when their counter is negative.
      if (l.key == 0) {
        l.visibility -= miss;
        remove = cf.visibility_deletion && l.visibility < 0.0;
      }
    }
    if (remove) {
      ++c.health.landmarks_deleted;
      continue;
    }
    if (kept != j) {
      p.landmarks[kept] = l;
      move_model(cf, p.landmark_models, j, p.landmark_models, kept);
    }
    ++kept;
  }
  p.particle.landmarks = kept;
  return log_w;
}

template <int R>
void update_particle(const ScanContext& c, ParticleRef p, std::span<const Observation> scan) noexcept {
  const FastSlamConfig& cf = c.config;
  std::array<Match, kMaxScanObservations> match_store{};
  const std::span<Match> matches(match_store.data(), scan.size());
  bool any_unkeyed = false;
  // FastSLAM 1.0 (seed 004 §4.2.2): the pose is drawn from the motion model first; steps 1-3 then run at the
  // drawn pose.
  if (cf.proposal == Proposal::kMotionModel) draw_pose(c, p.particle.pose, p.particle.motion_cov, p.particle);
  // Step 1, at the motion prediction (or at the draw).
  for (std::size_t i = 0; i < scan.size(); ++i) {
    matches[i] = scan[i].key > 0 ? associate_keyed<R>(c, p, scan[i]) : associate_unkeyed<R>(c, p, scan[i]);
    any_unkeyed = any_unkeyed || scan[i].key <= 0;
  }
  resolve_conflicts(matches);
  // Steps 2-3.
  double log_w = propose_and_draw<R>(c, p, scan, matches);
  // Step 4 at the drawn pose; `seen` protects the landmarks a detection was near from the miss count.
  std::array<bool, kMaxParticleLandmarks> seen{};
  const PoseVector& x = p.particle.pose;
  for (std::size_t i = 0; i < scan.size(); ++i) {
    const Match& m = matches[i];
    if (m.landmark >= 0) seen[static_cast<std::size_t>(m.landmark)] = true;
    switch (m.state) {
      case MatchState::kAssociated: {
        ParticleLandmark& l = p.landmarks[m.landmark];
        if (!update_point<R>(cf.sensor, x, scan[i], m.r_scale, l.mean, l.cov)) {
          ++c.health.numerical_failures;
          break;
        }
        ++c.health.associated;
        if (described(cf, scan[i])) {
          const std::span<float> model = model_of(cf, p.landmark_models, m.landmark);
          if (descriptor_examples(model) > 0) descriptor_add(model, scan[i].descriptor);
        }
        ++l.hits;
        l.visibility += 1.0;
        l.closest_range = std::min(l.closest_range, scan[i].z.range);
        l.type_one = l.closest_range < cf.d_min;  // type II is promoted once measured from within D_min
        break;
      }
      case MatchState::kNewKeyed: {
        // A second detection of the same new key in this scan waits for the next one.
        if (find_key(p.landmarks, p.particle.landmarks, scan[i].key) >= 0) break;
        ParticleLandmark l;
        if (!init_point<R>(cf.sensor, x, scan[i], l.mean, l.cov)) break;
        l.key = scan[i].key;
        l.visibility = 1.0;
        l.hits = 1;
        l.closest_range = scan[i].z.range;
        l.type_one = l.closest_range < cf.d_min;
        if (append_landmark(c, p, l)) {
          const std::span<float> model = model_of(cf, p.landmark_models, p.particle.landmarks - 1);
          if (!model.empty()) model[0] = 0.0F;
          if (described(cf, scan[i])) descriptor_start(model, scan[i].descriptor);
          seen[static_cast<std::size_t>(p.particle.landmarks - 1)] = true;
          ++c.health.landmarks_created;
        }
        break;
      }
      case MatchState::kLevelTwo:
        ++c.health.level_two;
        break;
      case MatchState::kDropped:
        // An unexplained detection still weights the particle: at the gate's edge of its landmark (keyed,
        // outside the gate) or like a new point (p0: unkeyed near-misses and the losers of a conflict).
        if (m.conflict || scan[i].key <= 0) {
          ++c.health.ambiguous;
          log_w += log_new_point<R>(cf, scan[i]);
        } else {
          ++c.health.gated;
          log_w += m.log_floor;
        }
        break;
    }
  }
  // Step 5, then the counters of the landmarks not seen (promoted ones count as seen).
  if (any_unkeyed) {
    const int before = p.particle.landmarks;
    log_w += manage_candidates<R>(c, p, scan, matches);
    for (int j = before; j < p.particle.landmarks; ++j) seen[static_cast<std::size_t>(j)] = true;
  }
  log_w += visibility_and_deletion<R>(c, p, std::span<const bool>(seen.data(), seen.size()));
  p.particle.last_log_likelihood = log_w;
  p.particle.log_weight += log_w;
}

template void update_particle<2>(const ScanContext&, ParticleRef, std::span<const Observation>) noexcept;
template void update_particle<3>(const ScanContext&, ParticleRef, std::span<const Observation>) noexcept;

}  // namespace cairn::particle::detail
