#pragma once
// The one fusion loop: odometry tracker → RoverSlam::predict_to → RoverSlam::process_frame, with the integrity
// monitor watching the filter and restarting it through the pipeline. cairn-fsw's estimate task, cairn-slam and
// the replay tests all run this object, so a figure a tool measures is a figure of the flight program.
//
// Where the prediction is cut decides the numbers (each predict_to is a discrete step), so the loop cuts the
// timeline only where the data does: at odometry sample times and at camera frame times. advance_to(t) goes to
// the newest sample at or before t, never to t itself; fuse_frame(t) goes exactly to the frame. The estimate
// task's own schedule (when it runs, its fusion time) therefore never changes the result, and a tool that feeds
// the same samples and frames in the same order gets the same trajectory bit for bit. What that costs: between
// frames the estimate lags the fusion time by up to one sample interval (5 ms at the gyro's 200 Hz). One
// exception: once the bus has been silent for longer than the fusion horizon, advance_to(t) predicts on to t, so
// that the pose keeps time through a CAN outage (the motion model coasts, then holds); a rover without any
// odometry (a camera alone) predicts at its frames only.
//
// No heap, no exceptions; every loop is bounded (kMaxPiecesPerAdvance).
#include <cstdint>

#include "cairn/core/time.hpp"
#include "cairn/integrity/integrity_monitor.hpp"
#include "cairn/odometry/odometry_tracker.hpp"
#include "cairn/slam/rover_slam.hpp"
#include "cairn/vision/feature_extractor.hpp"

namespace cairn::slam {

// Odometry pieces one advance may predict through: 160-sample buffers of two streams, twice over.
inline constexpr int kMaxPiecesPerAdvance = 4 * static_cast<int>(odometry::kTrackerCapacity);

struct FusionCounters {
  std::uint64_t frames_fused = 0;      // frames given to fuse_frame, suspended ones included
  std::uint64_t frames_suspended = 0;  // not given to vision: the monitor's dead-reckoning policy after a reset
};

// What one integrity check found and did.
struct IntegrityOutcome {
  integrity::Divergence divergence = integrity::Divergence::kNone;
  bool reset_applied = false;  // the policy wanted a reset now, and the pipeline restarted
};

class FusionLoop {
 public:
  // The loop drives these three; they outlive it and are initialised by the caller.
  FusionLoop(RoverSlam& slam, odometry::OdometryTracker& tracker, integrity::IntegrityMonitor& monitor) noexcept
      : slam_(slam), tracker_(tracker), monitor_(monitor) {}

  // The timeline starts at t for the tracker, the estimator and the monitor.
  void start(Timestamp t) noexcept;
  // Predicts through the tracker's whole pieces up to the newest sample at or before t (to t itself through a
  // silence of the bus longer than the fusion horizon).
  void advance_to(Timestamp t) noexcept;
  // One camera frame, in time order: the odometry up to its time, then the frame pipeline (or, while the
  // monitor suspends vision after a reset, the prediction alone).
  void fuse_frame(Timestamp t, const vision::FeatureFrame& features) noexcept;
  // The monitor's check at `now`; a reset when its policy says so, applied through RoverSlam::restart.
  IntegrityOutcome check_integrity(Timestamp now) noexcept;

  [[nodiscard]] const FusionCounters& counters() const noexcept { return counters_; }
  // The last odometry piece had wheels or gyro.
  [[nodiscard]] bool odometry_in_use() const noexcept { return odometry_in_use_; }
  [[nodiscard]] const RoverSlam& slam() const noexcept { return slam_; }

 private:
  void predict_pieces(Timestamp until) noexcept;

  RoverSlam& slam_;
  odometry::OdometryTracker& tracker_;
  integrity::IntegrityMonitor& monitor_;
  FusionCounters counters_{};
  Timestamp last_odometry_end_ = Timestamp::invalid();  // the end of the last input with wheels or gyro
  bool odometry_in_use_ = false;
};

}  // namespace cairn::slam
