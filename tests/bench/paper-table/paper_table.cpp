// toolchain/run bench paper-table: Table 1 of the paper, reproduced with cairn's estimator (spec §7.1).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cairn/bench/bench_report.hpp"
#include "cairn/bench/synthetic_filter.hpp"
#include "cairn/estimation/constant_velocity_model.hpp"
#include "cairn/estimation/ekf_state.hpp"
#include "cairn/estimation/ekf_update.hpp"
#include "cairn/sim/paper_study.hpp"

namespace {

using cairn::sim::PaperPath;

struct PaperRow {
  PaperPath path;
  int test;
  std::optional<double> mean;  // nullopt: the paper shows "–" (100% failures)
  std::optional<double> std_dev;
  double fail_pct;
};

// Table 1, exactly as printed (spec §7.1).
const PaperRow kPaper[] = {
    {PaperPath::kUShaped, 1, 1.79, 0.69, 0.0},          {PaperPath::kUShaped, 2, 8.02, 5.80, 0.0},
    {PaperPath::kUShaped, 3, 3.67, 0.84, 0.0},          {PaperPath::kUShaped, 4, std::nullopt, std::nullopt, 100.0},
    {PaperPath::kUShaped, 5, 41.03, 16.18, 76.7},       {PaperPath::kUShaped, 6, 4.19, 0.93, 0.0},
    {PaperPath::kSShaped, 1, 6.81, 3.53, 0.0},          {PaperPath::kSShaped, 2, 26.12, 20.78, 86.67},
    {PaperPath::kSShaped, 3, 10.95, 6.64, 0.0},         {PaperPath::kSShaped, 4, 18.34, 5.67, 90.0},
    {PaperPath::kSShaped, 5, std::nullopt, std::nullopt, 100.0}, {PaperPath::kSShaped, 6, 13.22, 6.52, 0.0},
    {PaperPath::kContinualLost, 1, 11.69, 3.18, 0.0},   {PaperPath::kContinualLost, 2, 30.07, 14.49, 70.0},
    {PaperPath::kContinualLost, 3, 25.34, 10.9, 6.67},  {PaperPath::kContinualLost, 4, std::nullopt, std::nullopt, 100.0},
    {PaperPath::kContinualLost, 5, std::nullopt, std::nullopt, 100.0}, {PaperPath::kContinualLost, 6, 25.75, 6.25, 0.0},
    {PaperPath::kSShapedRandomWalk, 1, 2.54, 1.24, 0.0}, {PaperPath::kSShapedRandomWalk, 2, 20.89, 13.66, 0.0},
    {PaperPath::kSShapedRandomWalk, 3, 3.80, 1.10, 0.0}, {PaperPath::kSShapedRandomWalk, 4, 32.97, 7.10, 0.0},
    {PaperPath::kSShapedRandomWalk, 5, 29.75, 7.87, 0.0}, {PaperPath::kSShapedRandomWalk, 6, 3.57, 0.86, 0.0},
};

std::string cell(std::optional<double> v) {
  if (!v) return "–";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", *v);
  return buf;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');) out.push_back(item);
  return out;
}


// ---- Fig. 7: predict + update time against the number of map features -----------------------------------
// The paper times its SLAM on the U-shaped configuration with a growing map. Here the map is built directly so
// that only its size changes: N features as N XYZ points (n = 13 + 3N), or as N/10 rigid bodies of 10 body
// points (n = 13 + 7N/10, spec §5, Eq. 50). Each frame has the same 56 measurement rows, about the U test's
// ~30 matched points: 28 point observations of 2 rows, or 8 virtual observations of 7 rows, each touching the
// camera pose and one landmark. The rigid-body frame also normalises every body quaternion (spec §6.6).
namespace est = cairn::estimation;

// The synthetic frame (tests/bench/support) with the U test's motion noise and frame rate, and a dense,
// well-conditioned covariance (a real map is fully correlated).
const cairn::bench::SyntheticFilterConfig kTimingFilter{est::ConstantVelocityConfig{30.0, 1.0}, 1.0 / 15, 1e-2, 1e-4};

// Minimum over repetitions of one predict + update; negative if the filter refused the frame.
double predict_update_ms(int landmarks, int width, int block_rows, int reps) {
  return cairn::bench::predict_update_ms(kTimingFilter, landmarks, width, block_rows, 56, reps);
}

}  // namespace

int main(int argc, char** argv) {
  cairn::bench::BenchReport report("paper-table", argc, argv);
  int runs = 30;
  int threads = static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));
  std::vector<PaperPath> paths(std::begin(cairn::sim::kAllPaperPaths), std::end(cairn::sim::kAllPaperPaths));
  std::vector<int> tests{1, 2, 3, 4, 5, 6};
  bool table = true, fig7 = true;
  std::string fig7_json = "paper-table-fig7.json", fig7_png = "paper-table-fig7.png";
  if (!report.json_path().empty()) {
    std::string base = report.json_path();
    if (base.size() > 5 && base.substr(base.size() - 5) == ".json") base.resize(base.size() - 5);
    fig7_json = base + "-fig7.json";
    fig7_png = base + "-fig7.png";
  }
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--runs" && i + 1 < argc) {
      runs = std::atoi(argv[++i]);
    } else if (a == "--threads" && i + 1 < argc) {
      threads = std::atoi(argv[++i]);
    } else if (a == "--paths" && i + 1 < argc) {
      paths.clear();
      for (const auto& p : split(argv[++i])) {
        PaperPath path;
        if (!cairn::sim::parse_paper_path(p, path)) {
          std::fprintf(stderr, "paper-table: unknown path '%s' (u, s, lost, s+r)\n", p.c_str());
          return 2;
        }
        paths.push_back(path);
      }
    } else if (a == "--no-table") {
      table = false;
    } else if (a == "--no-fig7") {
      fig7 = false;
    } else if (a == "--tests" && i + 1 < argc) {
      tests.clear();
      for (const auto& t : split(argv[++i])) tests.push_back(std::atoi(t.c_str()));
    } else {
      std::fprintf(stderr, "usage: cairn-bench-paper-table [--runs N] [--threads T] [--paths u,s,lost,s+r] [--tests 1,..,6]\n"
                           "                             [--no-table] [--no-fig7]\n");
      return 2;
    }
  }
  if (runs < 1 || threads < 1) {
    std::fprintf(stderr, "paper-table: --runs and --threads must be positive\n");
    return 2;
  }

  struct Job {
    PaperPath path;
    int test;
    int run;
  };
  std::vector<Job> jobs;
  if (!table) paths.clear();
  for (PaperPath p : paths) {
    for (int t : tests) {
      for (int r = 0; r < runs; ++r) jobs.push_back({p, t, r});
    }
  }
  std::vector<cairn::sim::PaperRunResult> results(jobs.size());
  std::vector<std::uint64_t> seeds(jobs.size());
  std::atomic<std::size_t> next{0};
  std::atomic<std::size_t> done{0};
  std::mutex print_mutex;
  const auto start = std::chrono::steady_clock::now();
  const cairn::sim::PaperRunOptions options;
  auto worker = [&] {
    for (std::size_t j = next++; j < jobs.size(); j = next++) {
      seeds[j] = 1000ULL * static_cast<unsigned>(jobs[j].test) + static_cast<unsigned>(jobs[j].run) + 1;
      results[j] = cairn::sim::run_paper(jobs[j].path, jobs[j].test, seeds[j], options);
      results[j].estimate.clear();
      results[j].truth.clear();
      const std::size_t d = ++done;
      const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::lock_guard lock(print_mutex);
      std::fprintf(stderr, "\r[paper-table] %zu/%zu runs, %.0f s elapsed, about %.0f s left   ", d, jobs.size(),
                   elapsed, elapsed / static_cast<double>(d) * static_cast<double>(jobs.size() - d));
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::fprintf(stderr, "\n");

  if (table) {
    // Every run, for the CI regression bounds and for looking at single seeds.
    std::string runs_csv = fig7_json;
    runs_csv.replace(runs_csv.size() - std::string("-fig7.json").size(), std::string::npos, "-runs.csv");
    if (FILE* f = std::fopen(runs_csv.c_str(), "w"); f != nullptr) {
      std::fprintf(f, "path,test,seed,mean_error,failed,scale,rigid_bodies,faults,seconds\n");
      for (std::size_t j = 0; j < jobs.size(); ++j) {
        const auto& r = results[j];
        std::fprintf(f, "%s,%d,%llu,%.4f,%d,%.4f,%d,%llu,%.2f\n", std::string(cairn::sim::name(jobs[j].path)).c_str(),
                     jobs[j].test, static_cast<unsigned long long>(seeds[j]), r.mean_error, r.failed ? 1 : 0, r.scale,
                     r.rigid_bodies_created, static_cast<unsigned long long>(r.faults), r.seconds);
      }
      std::fclose(f);
    }
    std::printf("\n| Path | Test | cairn mean | cairn std | cairn fail %% | paper mean | paper std | paper fail %% |\n");
    std::printf("|---|---|---|---|---|---|---|---|\n");
  }
  int at_or_below = 0, rows = 0;
  for (PaperPath p : paths) {
    for (int t : tests) {
      double sum = 0, sum_sq = 0;
      int ok = 0, failed = 0;
      for (std::size_t j = 0; j < jobs.size(); ++j) {
        if (jobs[j].path != p || jobs[j].test != t) continue;
        if (results[j].failed) {
          ++failed;
        } else {
          ++ok;
          sum += results[j].mean_error;
          sum_sq += results[j].mean_error * results[j].mean_error;
        }
      }
      std::optional<double> mean, sd;
      if (ok > 0) {
        mean = sum / ok;
        sd = ok > 1 ? std::sqrt(std::max(0.0, (sum_sq - ok * *mean * *mean) / (ok - 1))) : 0.0;
      }
      const double fail_pct = 100.0 * failed / static_cast<double>(ok + failed);
      const PaperRow* paper = nullptr;
      for (const auto& row : kPaper) {
        if (row.path == p && row.test == t) paper = &row;
      }
      const bool better = paper != nullptr && fail_pct <= paper->fail_pct + 1e-9 &&
                          (!paper->mean || (mean && *mean <= *paper->mean));
      at_or_below += better ? 1 : 0;
      ++rows;
      std::printf("| %s | %d | %s | %s | %.1f | %s | %s | %.1f |\n", std::string(cairn::sim::name(p)).c_str(), t,
                  cell(mean).c_str(), cell(sd).c_str(), fail_pct, cell(paper->mean).c_str(),
                  cell(paper->std_dev).c_str(), paper->fail_pct);
      nlohmann::json row{{"path", std::string(cairn::sim::name(p))}, {"test", t}, {"fail_pct", fail_pct},
                         {"paper_fail_pct", paper->fail_pct}, {"runs", ok + failed}};
      row["mean"] = mean ? nlohmann::json(*mean) : nlohmann::json(nullptr);
      row["std"] = sd ? nlohmann::json(*sd) : nlohmann::json(nullptr);
      row["paper_mean"] = paper->mean ? nlohmann::json(*paper->mean) : nlohmann::json(nullptr);
      row["paper_std"] = paper->std_dev ? nlohmann::json(*paper->std_dev) : nlohmann::json(nullptr);
      report.row(row);
    }
  }
  if (fig7) {
    // Fig. 7. Sizes up to the state ceiling: the point-only filter of N = 1360 features has n = 4093 ≤ 4096.
    std::printf("\nFig. 7: predict + update time (min thread-CPU ms) against the number of map features\n");
    std::printf("%9s %9s %9s %12s %12s %8s %8s\n", "features", "n_point", "n_rigid", "point ms", "rigid ms", "ratio",
                "n ratio²");
    nlohmann::json series = nlohmann::json::array();
    double last_ratio = 0.0;
    int last_features = 0;
    for (int bodies : {5, 10, 20, 30, 40, 50, 64, 100, 136}) {
      if (13 + 30 * bodies > est::kStateCeiling) continue;
      const int features = 10 * bodies;
      const int reps = features <= 300 ? 15 : 6;
      const double point_ms = predict_update_ms(features, 3, 2, reps);
      const double rigid_ms = predict_update_ms(bodies, 7, 7, reps);
      if (point_ms <= 0.0 || rigid_ms <= 0.0) {
        std::fprintf(stderr, "paper-table: the timing filter refused N = %d\n", features);
        continue;
      }
      const double n_point = 13.0 + 3.0 * features, n_rigid = 13.0 + 7.0 * bodies;
      const double theory = (n_rigid / n_point) * (n_rigid / n_point);
      std::printf("%9d %9.0f %9.0f %12.3f %12.3f %8.4f %8.4f\n", features, n_point, n_rigid, point_ms, rigid_ms,
                  rigid_ms / point_ms, theory);
      series.push_back({{"features", features}, {"n_point", n_point}, {"n_rigid", n_rigid}, {"point_ms", point_ms},
                        {"rigid_ms", rigid_ms}, {"ratio", rigid_ms / point_ms}, {"theory_ratio", theory}});
      last_ratio = rigid_ms / point_ms;
      last_features = features;
    }
    std::printf("rigid/point ratio at N = %d features: %.4f (target <= 0.06; Eq. 50 limit 49/900 = 0.0544)\n",
                last_features, last_ratio);
    report.metric("fig7_ratio_largest", last_ratio);
    report.metric("fig7_features_largest", last_features);
    std::ofstream out(fig7_json);
    out << nlohmann::json{{"asymptote", 49.0 / 900.0}, {"series", series}}.dump(1) << "\n";
    if (!out) {
      std::fprintf(stderr, "paper-table: cannot write %s\n", fig7_json.c_str());
      return 1;
    }
    out.close();
    // The PNG comes from the plotting script (matplotlib) when the system Python has it.
    const std::string cmd = std::string("/usr/bin/python3 ") + CAIRN_SOURCE_DIR +
                            "/tests/bench/paper-table/plot_fig7.py '" + fig7_json + "' '" + fig7_png + "'";
    if (std::system(cmd.c_str()) == 0) {
      std::printf("Fig. 7 written to %s\n", fig7_png.c_str());
    } else {
      std::fprintf(stderr, "paper-table: no PNG (%s failed); the data is in %s\n", cmd.c_str(), fig7_json.c_str());
    }
  }
  std::printf("\n%d of %d rows at or below the paper's mean error and failure percentage; %d runs in %.0f s on %d threads.\n",
              at_or_below, rows, static_cast<int>(jobs.size()), seconds, threads);
  report.metric("rows_at_or_below_paper", at_or_below);
  report.metric("rows", rows);
  report.metric("runs_per_row", runs);
  report.metric("seconds", seconds);
  report.metric("threads", threads);
  return report.write() ? 0 : 1;
}
