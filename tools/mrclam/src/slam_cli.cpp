// The `slam` command line shared by `cairn-mrclam slam` and `cairn-slam` (slam_cli.hpp).
#include "cairn/mrclam/slam_cli.hpp"

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "cairn/mrclam/particle_slam.hpp"
#include "cairn/mrclam/slam2d.hpp"

namespace cairn::mrclam {
namespace {

void print_eval(const char* label, const eval::EvalResult& e) {
  if (!e.ok()) {
    std::printf("  %-10s evaluation failed: %s\n", label, e.error.c_str());
    return;
  }
  std::printf("  %-10s ATE RMSE %.3f m (mean %.3f, max %.3f), final error %.3f m, drift %.2f %% of %.2f m, %zu poses\n",
              label, e.ate_rmse_m, e.ate_mean_m, e.ate_max_m, e.final_error_m, e.final_error_pct, e.path_length_m,
              e.matched);
}

}  // namespace

int slam_usage(const char* prog) {
  std::cerr << "usage: " << prog
            << " --recording DIR [--out TRAJ.tum] [--map OUT] [--timing OUT] [--json] [--config FILE]\n"
               "    [--set KEY=VALUE]... [--estimator ekf|fastslam2|rbpf|me] [--particles M]\n"
               "    [--seed N] [--resample-threshold F] [--turn-bias]\n"
               "  planar EKF-SLAM of a recording: its CAN motion frames (WHEEL_ENCODERS or ACKERMANN) and its\n"
               "  detections.csv as range-bearing updates, run by fsw/exec's executive on logical time; the settings\n"
               "  of --config (default config/range-bearing.yaml) with the recording's own calibration\n"
               "  (recording.yaml calibration:); --set overrides one value of either (keys: docs/real-data.md)\n"
               "  (DIR may also come first without --recording; --tum is the same as --out)\n"
               "  --estimator: ekf (default), fastslam2 (FastSLAM 2.0), rbpf (seed 004's FastSLAM 1.0) or me (the\n"
               "  minimum-energy observer), on the same inputs, settings and calibration (docs/estimators.md); a\n"
               "  particle filter's M, seed and resampling threshold come from the settings file (fastslam.* or\n"
               "  rbpf.*), --particles, --seed and --resample-threshold override them; it carries the\n"
               "  turn-per-metre state only with --turn-bias\n";
  return 2;
}

int slam_command(const char* prog, const std::vector<std::string>& a) {
  if (a.empty()) return slam_usage(prog);
  std::string tum, map, timing, config;
  std::vector<std::string> sets;
  bool json = false;
  EstimatorKind kind = EstimatorKind::kEkf;
  // A particle filter's flags override the settings file's fastslam (rbpf) section once it is read.
  std::optional<int> particles;
  std::optional<std::uint64_t> seed;
  std::optional<double> resample_threshold;
  bool turn_bias = false;
  for (std::size_t i = 1; i < a.size(); ++i) {
    const bool has_value = i + 1 < a.size();
    if ((a[i] == "--out" || a[i] == "--tum") && has_value) {
      tum = a[++i];
    } else if (a[i] == "--map" && has_value) {
      map = a[++i];
    } else if (a[i] == "--config" && has_value) {
      config = a[++i];
    } else if (a[i] == "--set" && has_value) {
      sets.push_back(a[++i]);
    } else if (a[i] == "--timing" && has_value) {
      timing = a[++i];
    } else if (a[i] == "--estimator" && has_value) {
      if (!parse_estimator_kind(a[++i], kind)) {
        std::cerr << prog << ": --estimator " << a[i] << ": expected ekf, fastslam2, rbpf or me\n";
        return 2;
      }
    } else if (a[i] == "--turn-bias") {
      turn_bias = true;
    } else if (a[i] == "--resample-threshold" && has_value) {
      const std::string v = a[++i];
      std::size_t used = 0;
      double t = -1.0;
      try {
        t = std::stod(v, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != v.size() || !(t >= 0.0)) {
        std::cerr << prog << ": --resample-threshold " << v << ": expected a number >= 0\n";
        return 2;
      }
      resample_threshold = t;
    } else if ((a[i] == "--particles" || a[i] == "--seed") && has_value) {
      const std::string flag = a[i], v = a[++i];
      std::size_t used = 0;
      long long n = -1;
      try {
        n = std::stoll(v, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != v.size() || n < (flag == "--seed" ? 0 : 1)) {
        std::cerr << prog << ": " << flag << " " << v << ": expected a " << (flag == "--seed" ? "non-negative" : "positive")
                  << " integer\n";
        return 2;
      }
      if (flag == "--seed") {
        seed = static_cast<std::uint64_t>(n);
      } else {
        particles = n > 1'000'000 ? 1'000'000 : static_cast<int>(n);
      }
    } else if (a[i] == "--json") {
      json = true;
    } else if (a[i] == "--help" || a[i] == "-h") {
      slam_usage(prog);
      return 0;
    } else {
      std::cerr << prog << ": " << (a[i].starts_with("-") && !has_value ? "missing value or unknown argument '"
                                                                          : "unknown argument '")
                << a[i] << "' (range-bearing mode)\n";
      return slam_usage(prog);
    }
  }
  Slam2dOptions o = load_slam_options(a[0], config);
  for (const std::string& kv : sets) {
    if (!set_slam_option(o, kv)) {
      std::cerr << prog << ": unknown option or bad value '" << kv << "' (keys: docs/real-data.md)\n";
      return 2;
    }
  }
  FastSlamSettings& fastslam = kind == EstimatorKind::kRbpf ? o.settings.rbpf : o.settings.fastslam;
  if (particles) fastslam.particles = *particles;
  if (seed) fastslam.seed = *seed;
  if (resample_threshold) fastslam.resample_threshold = *resample_threshold;
  if (turn_bias) fastslam.estimate_turn_bias = true;
  Slam2dResult r;
  try {
    r = run_planar_estimator(kind, a[0], o);
  } catch (const UnsupportedRecording& e) {
    std::cerr << prog << ": " << e.what() << "\n";
    return 2;
  }
  if (!tum.empty() && !eval::write_tum(tum, r.estimate)) {
    std::cerr << tum << ": cannot write\n";
    return 1;
  }
  if (!map.empty()) {
    std::ofstream out(map);
    out << "# landmark,x_m,y_m,var_x,var_y\n";
    for (const auto& m : r.map) {
      out << m.source_id << "," << m.x << "," << m.y << "," << m.var_x << "," << m.var_y << "\n";
    }
  }
  if (!timing.empty()) {
    std::ofstream out(timing);
    out << "# landmarks,detections,ns\n";
    for (const auto& t : r.timing) out << t.landmarks << "," << t.detections << "," << t.ns << "\n";
  }
  // Inputs left out, in words once with the first place (the counts are in the summary and the JSON).
  if (r.detections_malformed > 0) {
    std::fprintf(stderr, "%s: warning: %zu detection lines were malformed and left out (the first: %s)\n", prog,
                 r.detections_malformed, r.first_malformed_detection.c_str());
  }
  if (r.can_malformed > 0) {
    std::fprintf(stderr, "%s: warning: %zu CAN lines were malformed and left out (the first: %s)\n", prog,
                 r.can_malformed, r.first_malformed_can_line.c_str());
  }
  if (r.rejected_frames > 0) {
    std::fprintf(stderr, "%s: warning: %zu CAN frames were refused by the frame validator (length, checksum or "
                 "rolling counter)\n", prog, r.rejected_frames);
  }
  if (json) {
    std::printf("{\"recording\":\"%s\",\"estimator\":\"%s\",\"ate_m\":%.6f,\"landmark_rms_m\":%.6f,\"nees\":%.4f,\"landmarks\":%d,"
                "\"executive_frames\":%llu,\"camera_drops\":0,\"camera_bad_frames\":0,\"can_rejected\":%zu,"
                "\"detections_malformed\":%zu,\"rejected_inputs\":%zu,\"aligned\":%s,\"unaligned\":%s}\n",
                a[0].c_str(), estimator_name(kind), r.aligned.ok() ? r.aligned.ate_rmse_m : -1.0, r.landmark_rms_m, r.nees_mean, r.landmarks,
                static_cast<unsigned long long>(r.ticks), r.rejected_frames + r.can_malformed, r.detections_malformed,
                r.rejected_frames + r.can_malformed + r.detections_malformed, r.aligned.ok() ? eval::to_json(r.aligned).c_str() : "null",
                r.unaligned.ok() ? eval::to_json(r.unaligned).c_str() : "null");
  } else {
    std::printf("%s: %zu frames (%zu rejected), %zu motion samples, %zu scans, %zu detections (%zu used), "
                "%zu accepted, %zu gated, %zu ambiguous, %zu landmarks created, %zu removed, %d in the map, "
                "%llu faults, %.1f s\n",
                a[0].c_str(), r.frames, r.rejected_frames, r.motion_samples, r.scans, r.detections,
                r.detections_used, r.accepted, r.gated, r.ambiguous, r.created, r.removed, r.landmarks,
                static_cast<unsigned long long>(r.faults), r.seconds);
    std::printf("  inputs dropped: can_rejected=%zu detections_malformed=%zu rejected_inputs=%zu\n",
                r.rejected_frames + r.can_malformed, r.detections_malformed,
                r.rejected_frames + r.can_malformed + r.detections_malformed);
    if (kind == EstimatorKind::kFastSlam2 || kind == EstimatorKind::kRbpf) {
      std::printf("  estimator %s: M = %d particles, seed %llu\n", estimator_name(kind), fastslam.particles,
                  static_cast<unsigned long long>(fastslam.seed));
    } else if (kind != EstimatorKind::kEkf) {
      std::printf("  estimator %s\n", estimator_name(kind));
    }
    print_eval("SE(3)", r.aligned);
    print_eval("unaligned", r.unaligned);
    std::printf("  landmark RMS %.3f m over %zu, pose NEES %.2f (3 dof) over %zu\n", r.landmark_rms_m,
                r.landmarks_compared, r.nees_mean, r.nees_count);
    std::printf("  executive (logical time, 10 ms minor frames): %llu frames, %llu slips, %zu queue overflows\n",
                static_cast<unsigned long long>(r.ticks), static_cast<unsigned long long>(r.executive_slips),
                r.queue_overflows);
  }
  return r.faults == 0 && r.prediction_failures == 0 && r.executive_failures == 0 ? 0 : 1;
}

}  // namespace cairn::mrclam
