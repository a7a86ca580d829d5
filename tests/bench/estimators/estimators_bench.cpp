// cairn-bench-estimators (docs/estimators.md): the EKF, FastSLAM 2.0 and seed 004's RBPF at M = 10, 30, 100 (three
// seeds each) and the minimum-energy observer on the same MRCLAM Dataset 6 recordings (robots 1-5) and on
// Victoria Park, through the same reader, decoder, executive schedule and score: ATE, final error, time per
// executive minor frame (p50, p99) and per scan, heap allocations in the replay loops. Needs ../shared/data;
// without it, it says so and exits 0 with null metrics. `--quick`: MRCLAM robots 1-5 with M = 30 and one seed
// only, no Victoria Park.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <unistd.h>

#include "cairn/bench/bench_report.hpp"
#include "cairn/mrclam/mrclam.hpp"
#include "cairn/mrclam/particle_slam.hpp"
#include "cairn/mrclam/slam2d.hpp"
#include "cairn/test/alloc_guard.hpp"

namespace {

namespace fs = std::filesystem;
using cairn::mrclam::EstimatorKind;

fs::path shared_dir() {
  if (const char* s = std::getenv("CAIRN_SHARED_DIR")) return s;
  return fs::path(CAIRN_SOURCE_DIR) / ".." / "shared";
}

void arm() { cairn::test::alloc_guard_arm(); }
void disarm() { cairn::test::alloc_guard_disarm(); }

// One estimator configuration: its key prefix, kind and FastSLAM settings.
struct Variant {
  std::string name;  // ekf, fastslam2_m10 .. _m100, rbpf_m10 .. _m100, me
  EstimatorKind kind;
  int particles = 0;
  std::vector<std::uint64_t> seeds{1};
  bool turn_bias = false;  // FastSLAM with the turn-per-metre state (--turn-bias)
};

// What a variant measured over all its runs.
struct Pooled {
  std::vector<std::int64_t> step_ns, scan_ns;
  std::uint64_t heap_allocs = 0, heap_calls = 0;
  bool ran = false;
};

double percentile_ms(std::vector<std::int64_t> v, double q) {
  if (v.empty()) return -1.0;
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())));
  return static_cast<double>(v[i]) / 1e6;
}

struct RunScore {
  double ate = -1.0, ate_unaligned = -1.0, final_error = -1.0, landmark_rms = -1.0, seconds = 0.0;
  bool supported = true;
  std::string why;
};

RunScore run_once(const Variant& v, std::uint64_t seed, const fs::path& rec, const cairn::mrclam::Slam2dOptions& base,
                  Pooled& pool) {
  cairn::mrclam::Slam2dOptions o = base;
  o.heap_arm = arm;
  o.heap_disarm = disarm;
  cairn::mrclam::FastSlamSettings& f = v.kind == EstimatorKind::kRbpf ? o.settings.rbpf : o.settings.fastslam;
  if (v.particles > 0) f.particles = v.particles;
  f.seed = seed;
  f.estimate_turn_bias = v.turn_bias;
  RunScore s;
  try {
    const cairn::mrclam::Slam2dResult r = cairn::mrclam::run_planar_estimator(v.kind, rec, o);
    const cairn::test::AllocCounts heap = cairn::test::alloc_guard_counts();
    pool.heap_allocs += heap.allocations;
    pool.heap_calls += heap.total();
    pool.step_ns.insert(pool.step_ns.end(), r.step_ns.begin(), r.step_ns.end());
    for (const auto& t : r.timing) pool.scan_ns.push_back(t.ns);
    pool.ran = true;
    s.ate = r.aligned.ok() ? r.aligned.ate_rmse_m : -1.0;
    s.ate_unaligned = r.unaligned.ok() ? r.unaligned.ate_rmse_m : -1.0;
    s.final_error = r.aligned.ok() ? r.aligned.final_error_m : -1.0;
    s.landmark_rms = r.landmark_rms_m;
    s.seconds = r.seconds;
  } catch (const cairn::mrclam::UnsupportedRecording& e) {
    s.supported = false;
    s.why = e.what();
  }
  return s;
}

// Runs every variant on one recording, with config/range-bearing.yaml and the recording's calibration; prints
// one line per variant and records the keys `NAME_<dataset>_...`.
void run_dataset(cairn::bench::BenchReport& report, const std::vector<Variant>& variants, const fs::path& rec,
                 const std::string& dataset, std::map<std::string, Pooled>& pools,
                 std::map<std::string, double>& ate_of) {
  const cairn::mrclam::Slam2dOptions options = cairn::mrclam::load_slam_options(rec);
  for (const Variant& v : variants) {
    std::vector<RunScore> runs;
    for (const std::uint64_t seed : v.seeds) runs.push_back(run_once(v, seed, rec, options, pools[v.name]));
    const std::string key = v.name + "_" + dataset;
    if (!runs.front().supported) {
      std::printf("  %-23s not supported: %s\n", v.name.c_str(), runs.front().why.c_str());
      report.metric_null(key + "_ate_m");
      continue;
    }
    double sum = 0.0, worst = 0.0, final_sum = 0.0, lm_sum = 0.0, ua_sum = 0.0, secs = 0.0;
    std::string per_seed;
    for (std::size_t k = 0; k < runs.size(); ++k) {
      sum += runs[k].ate;
      worst = std::max(worst, runs[k].ate);
      final_sum += runs[k].final_error;
      lm_sum += runs[k].landmark_rms;
      ua_sum += runs[k].ate_unaligned;
      secs += runs[k].seconds;
      char buf[32];
      std::snprintf(buf, sizeof buf, "%s%.3f", k == 0 ? "" : " ", runs[k].ate);
      per_seed += buf;
      if (runs.size() > 1) report.metric(key + "_ate_seed" + std::to_string(v.seeds[k]) + "_m", runs[k].ate);
    }
    const double n = static_cast<double>(runs.size());
    const double ate = sum / n;
    ate_of[key] = ate;
    report.metric(key + "_ate_m", ate);
    report.metric(key + "_ate_unaligned_m", ua_sum / n);
    report.metric(key + "_final_error_m", final_sum / n);
    report.metric(key + "_landmark_rms_m", lm_sum / n);
    if (runs.size() > 1) report.metric(key + "_ate_worst_m", worst);
    std::printf("  %-23s ATE %.3f m%s, unaligned %.3f m, final error %.3f m, landmark RMS %.3f m, %.1f s per run\n",
                v.name.c_str(), ate, runs.size() > 1 ? (" (mean of seeds: " + per_seed + ")").c_str() : "",
                ua_sum / n, final_sum / n, lm_sum / n, secs / n);
  }
}

}  // namespace

int main(int argc, char** argv) {
  cairn::bench::BenchReport report("estimators", argc, argv);
  bool quick = false;
  for (int i = 1; i < argc; ++i) quick = quick || std::strcmp(argv[i], "--quick") == 0;
  const fs::path data = shared_dir() / "data";
  const fs::path tmp = fs::temp_directory_path() / ("cairn-bench-estimators-" + std::to_string(::getpid()));
  const std::vector<std::uint64_t> seeds = quick ? std::vector<std::uint64_t>{1} : std::vector<std::uint64_t>{1, 2, 3};
  std::vector<Variant> variants = {{"ekf", EstimatorKind::kEkf, 0, {1}}};
  for (const int m : quick ? std::vector<int>{30} : std::vector<int>{10, 30, 100}) {
    variants.push_back({"fastslam2_m" + std::to_string(m), EstimatorKind::kFastSlam2, m, seeds});
  }
  if (!quick) variants.push_back({"fastslam2_m30_turn_bias", EstimatorKind::kFastSlam2, 30, seeds, true});
  for (const int m : quick ? std::vector<int>{30} : std::vector<int>{10, 30, 100}) {
    variants.push_back({"rbpf_m" + std::to_string(m), EstimatorKind::kRbpf, m, seeds});
  }
  variants.push_back({"me", EstimatorKind::kMinimumEnergy, 0, {1}});
  std::map<std::string, Pooled> pools;
  std::map<std::string, double> ate_of;

  const fs::path mrclam = data / "mrclam-ds6";
  if (!fs::exists(mrclam)) {
    std::printf("MRCLAM: %s absent, skipped\n", mrclam.c_str());
    for (const Variant& v : variants) report.metric_null(v.name + "_mrclam_robot1_ate_m");
  } else {
    std::printf("MRCLAM Dataset 6: the same recordings, settings (config/range-bearing.yaml), calibration (each "
                "robot's, fitted on the other four) and score for every estimator; the particle filters over seeds %s\n",
                quick ? "1" : "1, 2, 3 (the key is their mean)");
    int within = 0;
    for (int robot = 1; robot <= 5; ++robot) {
      const fs::path rec = tmp / ("robot" + std::to_string(robot));
      (void)cairn::mrclam::encode_robot(mrclam, robot, rec);
      std::printf("robot %d\n", robot);
      run_dataset(report, variants, rec, "mrclam_robot" + std::to_string(robot), pools, ate_of);
      const std::string r = "mrclam_robot" + std::to_string(robot);
      const double ratio = ate_of["fastslam2_m30_" + r] / ate_of["ekf_" + r];
      report.metric("fastslam2_m30_" + r + "_ate_over_ekf", ratio);
      if (ate_of.count("fastslam2_m30_turn_bias_" + r) > 0) {
        const double with_bias = ate_of["fastslam2_m30_turn_bias_" + r] / ate_of["ekf_" + r];
        report.metric("fastslam2_m30_turn_bias_" + r + "_ate_over_ekf", with_bias);
        std::printf("  FastSLAM 2.0 M = 30 / EKF: %.2f (target <= 1.5); with the turn-bias state %.2f\n", ratio,
                    with_bias);
      } else {
        std::printf("  FastSLAM 2.0 M = 30 / EKF: %.2f (target <= 1.5)\n", ratio);
      }
      within += ratio <= 1.5 ? 1 : 0;
      const double rbpf_ratio = ate_of["rbpf_m30_" + r] / ate_of["ekf_" + r];
      report.metric("rbpf_m30_" + r + "_ate_over_ekf", rbpf_ratio);
      std::printf("  RBPF (FastSLAM 1.0) M = 30 / EKF: %.2f\n", rbpf_ratio);
    }
    report.metric("fastslam2_m30_robots_within_1p5x_ekf", within);
    std::printf("target: FastSLAM 2.0 at M = 30 within 1.5x of the EKF's ATE on every robot: %d of 5\n\n", within);
  }

  const fs::path vp = data / "victoria-park";
  if (quick || !fs::exists(vp)) {
    std::printf("Victoria Park: %s\n\n", quick ? "left out (--quick)" : "absent, skipped");
  } else {
    const fs::path rec = tmp / "victoria-park";
    (void)cairn::mrclam::convert_victoria_park(vp, rec);
    std::printf("Victoria Park: against GPS (positions only), nearest-neighbour association, the same settings file\n");
    std::vector<Variant> vp_variants = {{"ekf", EstimatorKind::kEkf, 0, {1}},
                                        {"fastslam2_m30", EstimatorKind::kFastSlam2, 30, {1}},
                                        {"rbpf_m30", EstimatorKind::kRbpf, 30, {1}},
                                        {"me", EstimatorKind::kMinimumEnergy, 0, {1}}};
    std::map<std::string, Pooled> vp_pools;
    run_dataset(report, vp_variants, rec, "victoria", vp_pools, ate_of);
    for (const auto& [name, pool] : vp_pools) {
      if (!pool.ran) continue;
      report.metric(name + "_victoria_ms_per_step_p99", percentile_ms(pool.step_ns, 0.99));
      report.metric(name + "_victoria_heap_allocs_after_init", static_cast<double>(pool.heap_allocs));
      std::printf("  %-23s ms per minor frame p50 %.4f, p99 %.4f; per scan p50 %.4f, p99 %.4f; heap allocations %llu\n",
                  name.c_str(), percentile_ms(pool.step_ns, 0.5), percentile_ms(pool.step_ns, 0.99),
                  percentile_ms(pool.scan_ns, 0.5), percentile_ms(pool.scan_ns, 0.99),
                  static_cast<unsigned long long>(pool.heap_allocs));
    }
    std::printf("\n");
  }

  std::printf("cost on MRCLAM (all robots and seeds pooled; wall time on this host, load included):\n");
  std::printf("  estimator                ms/minor frame p50    p99   ms/scan p50    p99   heap allocations after init\n");
  for (const Variant& v : variants) {
    const Pooled& p = pools[v.name];
    if (!p.ran) continue;
    report.metric(v.name + "_ms_per_step_p50", percentile_ms(p.step_ns, 0.5));
    report.metric(v.name + "_ms_per_step_p99", percentile_ms(p.step_ns, 0.99));
    report.metric(v.name + "_ms_per_scan_p50", percentile_ms(p.scan_ns, 0.5));
    report.metric(v.name + "_ms_per_scan_p99", percentile_ms(p.scan_ns, 0.99));
    report.metric(v.name + "_heap_allocs_after_init", static_cast<double>(p.heap_allocs));
    report.metric(v.name + "_heap_calls_after_init", static_cast<double>(p.heap_calls));
    std::printf("  %-23s  %19.4f  %6.4f  %11.4f  %6.4f  %llu\n", v.name.c_str(), percentile_ms(p.step_ns, 0.5),
                percentile_ms(p.step_ns, 0.99), percentile_ms(p.scan_ns, 0.5), percentile_ms(p.scan_ns, 0.99),
                static_cast<unsigned long long>(p.heap_allocs));
  }
  fs::remove_all(tmp);
  return report.write() ? 0 : 1;
}
