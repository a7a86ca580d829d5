// cairn-bench-real-data (docs/real-data.md): MRCLAM Dataset 6 robots 1-5 and Victoria Park, converted to recordings and
// replayed through the decoder, the planar motion models and the range-bearing EKF-SLAM. See README.md and
// docs/real-data.md. Needs ../shared/data; without it, it says so and exits 0 with null metrics.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "cairn/bench/bench_report.hpp"
#include "cairn/mrclam/mrclam.hpp"
#include "cairn/mrclam/slam2d.hpp"
#include "cairn/test/alloc_guard.hpp"

namespace {

std::filesystem::path shared_dir() {
  if (const char* s = std::getenv("CAIRN_SHARED_DIR")) return s;
  return std::filesystem::path(CAIRN_SOURCE_DIR) / ".." / "shared";
}

void arm() { cairn::test::alloc_guard_arm(); }
void disarm() { cairn::test::alloc_guard_disarm(); }

struct LoroRun {
  double ate = -1.0, landmark_rms = -1.0, nees = 0.0;
  std::size_t landmarks = 0;
};

LoroRun run_with(const std::filesystem::path& rec, double offset, double scale, double yaw_scale, double per_m) {
  cairn::mrclam::Slam2dOptions o = cairn::mrclam::mrclam_slam_options();
  o.range_offset = offset;
  o.range_scale = scale;
  o.yaw_rate_scale = yaw_scale;
  o.range_sigma_per_m = per_m;
  o.record_timing = false;
  const cairn::mrclam::Slam2dResult r = cairn::mrclam::run_slam2d(rec, o);
  return {r.aligned.ok() ? r.aligned.ate_rmse_m : -1.0, r.landmark_rms_m, r.nees_mean, r.landmarks_compared};
}

// Leave one robot out (docs/real-data.md): for each robot k, on the four others only, fit the range model and
// the yaw-rate scale (fit_calibration), then choose the yaw-rate scale among {1, the midpoint, the fitted value}
// and σ_r per metre among {0.03, 0.05, 0.08} by (a) the most robots at ATE ≤ 0.2 m, ties by the RMS of their ATE
// (how 0.95 and 0.05 were chosen on all five) and (b) the RMS of their ATE alone; robot k then runs with the
// fitted values ("fit") and with each choice. The recordings tmp/robotN are those of the in-sample runs.
void leave_one_robot_out(cairn::bench::BenchReport& report, const std::filesystem::path& src,
                         const std::filesystem::path& tmp) {
  auto rec = [&](int robot) { return tmp / ("robot" + std::to_string(robot)); };
  std::printf("MRCLAM leave-one-robot-out: calibrations fitted and settings chosen on the other four robots\n");
  std::printf("robot  fit: offset  scale  yaw_scale | chosen (pass): yaw_scale  sigma_r/m | chosen (rms): yaw_scale  "
              "sigma_r/m | ATE fit / pass / rms [m] | landmark RMS fit / pass / rms [m]\n");
  double lm_sum = 0.0;
  std::size_t lm_n = 0;
  for (int k = 1; k <= 5; ++k) {
    std::vector<int> train;
    for (int r = 1; r <= 5; ++r) {
      if (r != k) train.push_back(r);
    }
    const cairn::mrclam::CalibrationFit f = cairn::mrclam::fit_calibration(src, train);
    const double yaw[3] = {1.0, 0.5 * (1.0 + f.yaw_rate_scale), f.yaw_rate_scale};
    const double per_m[3] = {0.03, 0.05, 0.08};
    double best_pass = 1e300, best_rms = 1e300;
    int pass_choice = 0, rms_choice = 0;
    for (int c = 0; c < 9; ++c) {
      double sum = 0.0;
      int passes = 0;
      for (const int r : train) {
        const double ate = run_with(rec(r), f.range_offset, f.range_scale, yaw[c / 3], per_m[c % 3]).ate;
        sum += ate * ate;
        passes += ate <= 0.20 ? 1 : 0;
      }
      const double rms = std::sqrt(sum / static_cast<double>(train.size()));
      if (rms - passes < best_pass) {  // a pass outweighs any RMS (all below 1 m)
        best_pass = rms - passes;
        pass_choice = c;
      }
      if (rms < best_rms) {
        best_rms = rms;
        rms_choice = c;
      }
    }
    const LoroRun fit = run_with(rec(k), f.range_offset, f.range_scale, f.yaw_rate_scale, 0.05);
    const LoroRun pass = run_with(rec(k), f.range_offset, f.range_scale, yaw[pass_choice / 3], per_m[pass_choice % 3]);
    const LoroRun rms = run_with(rec(k), f.range_offset, f.range_scale, yaw[rms_choice / 3], per_m[rms_choice % 3]);
    std::printf("%5d  %11.4f  %5.4f  %9.4f | %24.4f  %9.2f | %23.4f  %9.2f | %.3f / %.3f / %.3f | %.3f / %.3f / %.3f\n", k,
                f.range_offset, f.range_scale, f.yaw_rate_scale, yaw[pass_choice / 3], per_m[pass_choice % 3],
                yaw[rms_choice / 3], per_m[rms_choice % 3], fit.ate, pass.ate, rms.ate, fit.landmark_rms,
                pass.landmark_rms, rms.landmark_rms);
    const std::string key = "mrclam_robot" + std::to_string(k);
    report.metric(key + "_ate_loro_m", pass.ate);
    report.metric(key + "_landmark_rms_loro_m", pass.landmark_rms);
    report.metric(key + "_nees_loro", pass.nees);
    report.metric(key + "_ate_loro_rms_m", rms.ate);
    report.metric(key + "_landmark_rms_loro_rms_m", rms.landmark_rms);
    report.metric(key + "_ate_loro_fit_m", fit.ate);
    report.metric(key + "_landmark_rms_loro_fit_m", fit.landmark_rms);
    report.metric(key + "_loro_range_offset_m", f.range_offset);
    report.metric(key + "_loro_range_scale", f.range_scale);
    report.metric(key + "_loro_yaw_rate_scale_fit", f.yaw_rate_scale);
    report.metric(key + "_loro_yaw_rate_scale", yaw[pass_choice / 3]);
    report.metric(key + "_loro_range_sigma_per_m", per_m[pass_choice % 3]);
    lm_sum += pass.landmark_rms * pass.landmark_rms * static_cast<double>(pass.landmarks);
    lm_n += pass.landmarks;
  }
  const double pooled = lm_n > 0 ? std::sqrt(lm_sum / static_cast<double>(lm_n)) : -1.0;
  report.metric("mrclam_landmark_rms_loro_m", pooled);
  std::printf("landmark map RMS over all five maps, leave-one-robot-out (pass choice): %.3f m\n\n", pooled);
}

}  // namespace

int main(int argc, char** argv) {
  cairn::bench::BenchReport report("real-data", argc, argv);
  const std::filesystem::path data = shared_dir() / "data";
  const std::filesystem::path tmp =
      std::filesystem::temp_directory_path() / ("cairn-bench-real-data-" + std::to_string(::getpid()));
  const std::filesystem::path out_dir =
      report.json_path().empty() ? std::filesystem::path(".") : std::filesystem::path(report.json_path()).parent_path();

  // ---- MRCLAM Dataset 6 ----
  const std::filesystem::path mrclam = data / "mrclam-ds6";
  if (!std::filesystem::exists(mrclam)) {
    std::printf("MRCLAM: %s absent, skipped\n", mrclam.c_str());
  } else {
    std::printf("MRCLAM Dataset 6: planar EKF-SLAM, known association (barcodes), same settings for all robots\n");
    std::printf("robot  ATE_se2[m]  ATE_unaligned[m]  DR_ATE_se2[m]  DR_ATE_unaligned[m]  SLAM/DR  landmark_RMS[m]  "
                "NEES(3)  accepted  gated  heap_calls\n");
    double lm_sum = 0.0;
    std::size_t lm_n = 0;
    for (int robot = 1; robot <= 5; ++robot) {
      const std::filesystem::path rec = tmp / ("robot" + std::to_string(robot));
      (void)cairn::mrclam::encode_robot(mrclam, robot, rec);
      const cairn::mrclam::DeadReckonResult dr = cairn::mrclam::dead_reckon(rec);
      cairn::mrclam::Slam2dOptions o = cairn::mrclam::mrclam_slam_options();
      o.heap_arm = arm;
      o.heap_disarm = disarm;
      const cairn::mrclam::Slam2dResult r = cairn::mrclam::run_slam2d(rec, o);
      const std::uint64_t heap = cairn::test::alloc_guard_counts().total();
      const std::string k = "mrclam_robot" + std::to_string(robot);
      report.metric(k + "_ate_m", r.aligned.ate_rmse_m);
      report.metric(k + "_ate_unaligned_m", r.unaligned.ate_rmse_m);
      report.metric(k + "_dr_ate_m", dr.aligned.ate_rmse_m);
      report.metric(k + "_dr_ate_unaligned_m", dr.unaligned.ate_rmse_m);
      report.metric(k + "_landmark_rms_m", r.landmark_rms_m);
      report.metric(k + "_nees", r.nees_mean);
      report.metric(k + "_heap_calls", static_cast<double>(heap));
      report.metric(k + "_executive_frames", static_cast<double>(r.ticks));
      lm_sum += r.landmark_rms_m * r.landmark_rms_m * static_cast<double>(r.landmarks_compared);
      lm_n += r.landmarks_compared;
      std::printf("%5d  %10.3f  %16.3f  %13.3f  %19.3f  %7.2f  %15.3f  %7.2f  %8zu  %5zu  %10llu\n", robot,
                  r.aligned.ate_rmse_m, r.unaligned.ate_rmse_m, dr.aligned.ate_rmse_m, dr.unaligned.ate_rmse_m,
                  r.aligned.ate_rmse_m / dr.aligned.ate_rmse_m, r.landmark_rms_m, r.nees_mean, r.accepted, r.gated,
                  static_cast<unsigned long long>(heap));
    }
    const double pooled = lm_n > 0 ? std::sqrt(lm_sum / static_cast<double>(lm_n)) : -1.0;
    report.metric("mrclam_landmark_rms_m", pooled);
    std::printf("landmark map RMS over all robots' maps (%zu landmarks): %.3f m\n", lm_n, pooled);
    std::printf("targets: ATE <= 0.20 m and <= 50 %% of DR (SLAM/DR <= 0.5); landmark RMS <= 0.20 m; "
                "textbook EKF-SLAM 0.26-0.6 m\n\n");
    leave_one_robot_out(report, mrclam, tmp);
  }

  // ---- Victoria Park ----
  const std::filesystem::path vp = data / "victoria-park";
  if (!std::filesystem::exists(vp)) {
    std::printf("Victoria Park: %s absent, skipped\n", vp.c_str());
  } else {
    const std::filesystem::path rec = tmp / "victoria-park";
    const cairn::mrclam::VictoriaConvertResult c = cairn::mrclam::convert_victoria_park(vp, rec);
    cairn::mrclam::Slam2dOptions o = cairn::mrclam::victoria_slam_options();
    o.heap_arm = arm;
    o.heap_disarm = disarm;
    const cairn::mrclam::Slam2dResult r = cairn::mrclam::run_slam2d(rec, o);
    const std::uint64_t heap = cairn::test::alloc_guard_counts().total();
    const double span = r.estimate.empty() ? 0.0 : (r.estimate.back().t - r.estimate.front().t).seconds_f();
    double max_ns = 0.0, sum_ns = 0.0;
    for (const auto& t : r.timing) {
      max_ns = std::max(max_ns, static_cast<double>(t.ns));
      sum_ns += static_cast<double>(t.ns);
    }
    std::printf("Victoria Park: %zu ACKERMANN frames, %zu scans, %zu detections (%zu within range), %.1f s run\n",
                c.frames, r.scans, r.detections, r.detections_used, span);
    std::printf("  target: path within 5 m RMS of GPS where GPS is valid\n");
    std::printf("  path vs GPS (SE(2)-aligned, %zu poses matched to a fix within 20 ms; %zu glitch left out): RMS %.3f m, mean %.3f, max %.3f\n",
                r.aligned.matched, c.gps_glitches, r.aligned.ate_rmse_m, r.aligned.ate_mean_m, r.aligned.ate_max_m);
    std::printf("  landmarks: %d in the map (%zu created, %zu removed in probation), %zu updates accepted, "
                "%zu gated, %zu ambiguous\n",
                r.landmarks, r.created, r.removed, r.accepted, r.gated, r.ambiguous);
    std::printf("  per-scan cost: mean %.1f us, max %.1f us; replay loop %.2f s; heap calls in the loop %llu\n",
                sum_ns / std::max<std::size_t>(1, r.timing.size()) / 1e3, max_ns / 1e3, r.seconds,
                static_cast<unsigned long long>(heap));
    // Cost against map size, binned by 25 landmarks.
    std::printf("  landmarks  scans  mean_us  p_max_us\n");
    for (int lo = 0; lo < 1000; lo += 25) {
      double s = 0.0, m = 0.0;
      int n = 0;
      for (const auto& t : r.timing) {
        if (t.landmarks >= lo && t.landmarks < lo + 25) {
          s += static_cast<double>(t.ns);
          m = std::max(m, static_cast<double>(t.ns));
          ++n;
        }
      }
      if (n > 0) std::printf("  %4d-%-4d  %5d  %7.1f  %8.1f\n", lo, lo + 24, n, s / n / 1e3, m / 1e3);
    }
    std::printf("  executive (fsw/exec, logical time, 10 ms minor frames can_rx -> detections -> estimate): "
                "%llu frames, %llu slips\n",
                static_cast<unsigned long long>(r.ticks), static_cast<unsigned long long>(r.executive_slips));
    // Rigid-body fusion does not apply to 2-D landmarks, so the cost is reported without it.
    std::printf(
        "  rigid-body fusion: not applicable, so no cost with it is reported. A rigid body (spec section 2) is\n"
        "    a 6-DoF pose fused from >= 3 confirmed XYZ points, observed by a virtual 6-DoF pose measurement\n"
        "    from the points matched in one camera frame; the trees are 2-D points (height never observed) seen\n"
        "    one range-bearing pair at a time by a planar laser, so a body's roll, pitch and height are\n"
        "    unobservable and no 6-DoF virtual observation can be formed (docs/real-data.md).\n");
    report.metric("victoria_rigid_body_applicable", 0.0);
    report.metric("victoria_executive_frames", static_cast<double>(r.ticks));
    report.metric("victoria_gps_rms_m", r.aligned.ate_rmse_m);
    report.metric("victoria_landmarks", r.landmarks);
    report.metric("victoria_duration_s", span);
    report.metric("victoria_scan_mean_us", sum_ns / std::max<std::size_t>(1, r.timing.size()) / 1e3);
    report.metric("victoria_scan_max_us", max_ns / 1e3);
    report.metric("victoria_heap_calls", static_cast<double>(heap));
    const std::filesystem::path csv = out_dir / "real-data-victoria-timing.csv";
    {
      std::ofstream f(csv);
      f << "landmarks,detections,ns\n";
      for (const auto& t : r.timing) f << t.landmarks << "," << t.detections << "," << t.ns << "\n";
    }
    const std::filesystem::path png = out_dir / "real-data-victoria-timing.png";
    const std::string cmd = "/usr/bin/python3 " + (std::filesystem::path(CAIRN_SOURCE_DIR) / "tests/bench/real-data/plot_timing.py").string() +
                            " " + csv.string() + " " + png.string() + " >/dev/null 2>&1";
    if (std::filesystem::exists("/usr/bin/python3") && std::system(cmd.c_str()) == 0) {
      std::printf("  per-step time vs map size: %s (data %s)\n", png.c_str(), csv.c_str());
    } else {
      std::printf("  per-step time vs map size: %s (no plot: /usr/bin/python3 with matplotlib missing)\n", csv.c_str());
    }
  }
  std::filesystem::remove_all(tmp);
  return report.write() ? 0 : 1;
}
