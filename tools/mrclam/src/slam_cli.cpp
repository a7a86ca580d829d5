// The `slam` command line shared by `cairn-mrclam slam` and `cairn-slam` (slam_cli.hpp).
#include "cairn/mrclam/slam_cli.hpp"

#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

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
               "    [--set KEY=VALUE]...\n"
               "  planar EKF-SLAM of a recording: its CAN motion frames (WHEEL_ENCODERS or ACKERMANN) and its\n"
               "  detections.csv as range-bearing updates, run by fsw/exec's executive on logical time; the settings\n"
               "  of --config (default config/range-bearing.yaml) with the recording's own calibration\n"
               "  (recording.yaml calibration:); --set overrides one value of either (keys: docs/real-data.md)\n"
               "  (DIR may also come first without --recording; --tum is the same as --out)\n";
  return 2;
}

int slam_command(const char* prog, const std::vector<std::string>& a) {
  if (a.empty()) return slam_usage(prog);
  std::string tum, map, timing, config;
  std::vector<std::string> sets;
  bool json = false;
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
  const Slam2dResult r = run_slam2d(a[0], o);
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
    std::printf("{\"recording\":\"%s\",\"ate_m\":%.6f,\"landmark_rms_m\":%.6f,\"nees\":%.4f,\"landmarks\":%d,"
                "\"executive_frames\":%llu,\"camera_drops\":0,\"camera_bad_frames\":0,\"can_rejected\":%zu,"
                "\"detections_malformed\":%zu,\"rejected_inputs\":%zu,\"aligned\":%s,\"unaligned\":%s}\n",
                a[0].c_str(), r.aligned.ok() ? r.aligned.ate_rmse_m : -1.0, r.landmark_rms_m, r.nees_mean, r.landmarks,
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
