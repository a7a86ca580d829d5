#include "cairn/slam/fusion_loop.hpp"

#include <algorithm>

namespace cairn::slam {

void FusionLoop::start(Timestamp t) noexcept {
  tracker_.reset(t);
  (void)slam_.predict_to(t, estimation::RoverInput{});
  monitor_.start(slam_.estimator(), t);
  last_odometry_end_ = t;
}

void FusionLoop::predict_pieces(Timestamp until) noexcept {
  estimation::RoverInput u;
  Timestamp end;
  for (int i = 0; i < kMaxPiecesPerAdvance && ok(tracker_.next_input(until, u, end)); ++i) {
    // How long the odometry has been silent when this piece starts: the motion model keeps the last velocity
    // through a short total silence and holds the pose after it (rover_motion_model.hpp).
    const bool input_valid = u.wheels_valid || u.gyro_valid;
    const Timestamp piece_start = slam_.time();
    u.silence_s = input_valid || !piece_start.valid() || !last_odometry_end_.valid()
                      ? 0.0
                      : std::max(0.0, (piece_start - last_odometry_end_).seconds_f());
    (void)slam_.predict_to(end, u);  // a rejected input is counted by the estimator
    monitor_.observe_input(end, u);
    if (input_valid) last_odometry_end_ = end;
    odometry_in_use_ = input_valid;
  }
}

void FusionLoop::advance_to(Timestamp t) noexcept {
  const Timestamp newest = tracker_.newest_sample_at_or_before(t);
  // A bus that has spoken and then fallen silent for longer than the fusion horizon: no sample will cut this
  // stretch, so the prediction goes on to t and the pose keeps time (only then does the caller's schedule show in
  // the numbers). A rover that never had odometry (a camera alone) predicts at its frames only.
  const bool silent = tracker_.newest_time().valid() && (!newest.valid() || t - newest > tracker_.config().fusion_horizon);
  predict_pieces(silent ? t : newest);
}

void FusionLoop::fuse_frame(Timestamp t, const vision::FeatureFrame& features) noexcept {
  predict_pieces(t);
  ++counters_.frames_fused;
  if (monitor_.vision_suspended(t)) {
    ++counters_.frames_suspended;  // dead-reckoning policy after a reset: odometry only for a while
    return;
  }
  (void)slam_.process_frame(t, features);
}

IntegrityOutcome FusionLoop::check_integrity(Timestamp now) noexcept {
  IntegrityOutcome out;
  out.divergence = monitor_.check(slam_.estimator(), now);
  if (out.divergence == integrity::Divergence::kNone) return out;
  if (!monitor_.reset_due(out.divergence, now)) return out;
  const integrity::ResetPlan plan = monitor_.plan_reset(slam_.estimator(), out.divergence);
  (void)slam_.restart(plan.from_state ? plan.x.data() : nullptr, estimation::view(plan.p));
  monitor_.reset_applied(slam_.estimator(), now);
  out.reset_applied = true;
  return out;
}

}  // namespace cairn::slam
