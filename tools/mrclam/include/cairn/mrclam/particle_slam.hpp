#pragma once
// The peers of the planar EKF runner (slam2d.hpp) on range-bearing recordings (docs/estimators.md): FastSLAM 2.0
// (fsw/particle), seed 004's RBPF (the same filter as FastSLAM 1.0) and the minimum-energy observer (fsw/estimation min_energy_observer.hpp), fed by the same reader,
// decoder and executive schedule and scored the same way, so `Slam2dResult` compares them directly. Their noise,
// gates, robust weighting and calibration are the EKF runner's own `options.settings` (config/range-bearing.yaml)
// and `options.calibration` (recording.yaml); FastSLAM's M, seed and resampling threshold, which the EKF has no
// counterpart for, are `options.settings.fastslam` (the same file's fastslam section).
#include <filesystem>
#include <stdexcept>
#include <string>

#include "cairn/mrclam/slam2d.hpp"

namespace cairn::mrclam {

enum class EstimatorKind { kEkf, kFastSlam2, kRbpf, kMinimumEnergy };

// "ekf", "fastslam2", "rbpf", "me"; false for anything else.
[[nodiscard]] bool parse_estimator_kind(const std::string& name, EstimatorKind& kind);
[[nodiscard]] const char* estimator_name(EstimatorKind kind);

// A recording of a kind the estimator does not support (thrown before any work, with what is missing).
class UnsupportedRecording : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Each runs one recording like run_slam2d. Throws UnsupportedRecording or std::runtime_error (bad recording).
Slam2dResult run_fastslam2(const std::filesystem::path& recording, const Slam2dOptions& options);
// Seed 004's RBPF (fsw/particle rbpf.hpp) with M, seed and resampling from `options.settings.rbpf`.
Slam2dResult run_rbpf(const std::filesystem::path& recording, const Slam2dOptions& options);
Slam2dResult run_minimum_energy(const std::filesystem::path& recording, const Slam2dOptions& options);

// The dispatch of `--estimator`: run_slam2d, run_fastslam2, run_rbpf or run_minimum_energy.
Slam2dResult run_planar_estimator(EstimatorKind kind, const std::filesystem::path& recording,
                                  const Slam2dOptions& options);

}  // namespace cairn::mrclam
