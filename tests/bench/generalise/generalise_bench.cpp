// cairn-bench-generalise (README.md): rendered drives beyond the demo's, through cairn-fsw's fast replay with the
// one committed configuration. A grid of seeds x cases, each case one factor changed from the baseline drive
// (cruise speed, terrain, lens, wheel slip); each run scored against the ground truth and against the same
// drive's dead reckoning (cairn-fsw --dead-reckoning), by tools/eval's metrics (the demo's SE(3) alignment).
// Recordings are cached under build/bench/generalise-cache by their cairn-sim arguments.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

#include "cairn/bench/bench_report.hpp"
#include "cairn/eval/metrics.hpp"
#include "cairn/eval/trajectory.hpp"

namespace fs = std::filesystem;

namespace {

struct Case {
  const char* name;
  const char* sim_args;  // what it changes from the baseline
  bool camera_of_baseline;  // CAN-only change: the baseline's frames are reused (rendered once)
};

// One factor at a time from the baseline (the default Mars-yard drive, pinhole camera).
const std::vector<Case> kCases = {
    {"baseline", "", false},
    {"speed-0.3", "--speed 0.3", false},
    {"speed-3", "--speed 3", false},
    {"ripples", "--terrain ripples", false},
    {"fisheye", "--lens fisheye", false},
    {"omni", "--lens omni", false},
    {"slip", "--slip-episodes 2", true},
};

struct Args {
  std::vector<long> seeds{1, 2, 3};
  double duration = 30.0;
  std::vector<std::string> cases;
  int threads = 2;
  bool rerender = false;
  fs::path cache;
};

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof(b), "%g", v);
  return b;
}

// Runs a shell command with its output to `log`; true on exit status 0.
bool run(const std::string& command, const fs::path& log) {
  const std::string full = command + " >" + log.string() + " 2>&1";
  const int rc = std::system(full.c_str());
  return rc != -1 && WIFEXITED(rc) && WEXITSTATUS(rc) == 0;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The number after `key=` in cairn-fsw's exit lines (-1 when absent).
double field(const std::string& text, const std::string& key) {
  const auto at = text.find(key + "=");
  if (at == std::string::npos) return -1.0;
  return std::atof(text.c_str() + at + key.size() + 1);
}

// "N dropped" of cairn-fsw's done line.
double dropped(const std::string& text) {
  const auto done = text.find("cairn-fsw: done:");
  if (done == std::string::npos) return -1.0;
  const auto at = text.find(" dropped)", done);
  if (at == std::string::npos) return -1.0;
  auto start = text.rfind(' ', at - 1);
  return std::atof(text.c_str() + start + 1);
}

struct Score {
  bool ok = false;
  std::string error;
  double ate = 0.0, final_pct = 0.0, path_m = 0.0;
};

Score score(const fs::path& gt_file, const fs::path& est_file) {
  Score s;
  const auto gt = cairn::eval::read_tum(gt_file.string());
  const auto est = cairn::eval::read_tum(est_file.string());
  if (!gt.ok() || !est.ok()) {
    s.error = !gt.ok() ? gt.error : est.error;
    return s;
  }
  cairn::eval::EvalOptions o;  // SE(3) alignment, 20 ms association: the demo's
  const cairn::eval::EvalResult r = cairn::eval::evaluate(gt.trajectory, est.trajectory, o);
  if (!r.ok()) {
    s.error = r.error;
    return s;
  }
  s.ok = true;
  s.ate = r.ate_rmse_m;
  s.final_pct = r.final_error_pct;
  s.path_m = r.path_length_m;
  return s;
}

struct Row {
  std::string case_name;
  long seed = 0;
  bool ok = false;
  std::string error;
  double path_m = 0.0, ate = 0.0, final_pct = 0.0, dr_ate = 0.0, dr_final_pct = 0.0;
  double ate_gain = 0.0, final_gain = 0.0;
  double frames = 0.0, frames_lost = 0.0, frames_dropped = 0.0, lost_events = 0.0, landmarks = 0.0;
  double fsw_wall_s = 0.0, render_wall_s = 0.0;
};

int usage(const char* why) {
  std::fprintf(stderr,
               "generalise: %s\nusage: cairn-bench-generalise [--seeds 1,2,3] [--duration S] [--cases a,b,...] "
               "[--threads N] [--rerender] [--cache DIR]\n  cases:",
               why);
  for (const Case& c : kCases) std::fprintf(stderr, " %s", c.name);
  std::fprintf(stderr, "\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  cairn::bench::BenchReport report("generalise", argc, argv);
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has = i + 1 < argc;
    if (arg == "--seeds" && has) {
      a.seeds.clear();
      for (const std::string& s : split(argv[++i])) a.seeds.push_back(std::atol(s.c_str()));
    } else if (arg == "--duration" && has) {
      a.duration = std::atof(argv[++i]);
    } else if (arg == "--cases" && has) {
      a.cases = split(argv[++i]);
    } else if (arg == "--threads" && has) {
      a.threads = std::max(1, std::atoi(argv[++i]));
    } else if (arg == "--rerender") {
      a.rerender = true;
    } else if (arg == "--cache" && has) {
      a.cache = argv[++i];
    } else {
      return usage(("unexpected argument '" + arg + "'").c_str());
    }
  }
  if (a.seeds.empty() || !(a.duration > 1.0)) return usage("need at least one seed and a duration > 1 s");
  std::vector<Case> cases;
  for (const Case& c : kCases) {
    if (a.cases.empty() || std::find(a.cases.begin(), a.cases.end(), c.name) != a.cases.end()) cases.push_back(c);
  }
  if (cases.empty()) return usage("no known case in --cases");

  std::error_code ec;
  const fs::path bin = fs::read_symlink("/proc/self/exe", ec).parent_path();
  const fs::path source = CAIRN_SOURCE_DIR;
  const fs::path config = source / "config" / "rover.yaml";
  const fs::path out_dir = report.json_path().empty() ? fs::path("build/bench") : fs::path(report.json_path()).parent_path();
  if (a.cache.empty()) a.cache = out_dir / "generalise-cache";
  for (const char* tool : {"cairn-sim", "cairn-fsw", "cairn-ground"}) {
    if (access((bin / tool).c_str(), X_OK) != 0) {
      std::fprintf(stderr, "generalise: %s is not built in %s\n", tool, bin.c_str());
      return 1;
    }
  }
  const fs::path work = out_dir / "generalise-runs";
  fs::create_directories(work);
  fs::create_directories(a.cache);

  // A recording's folder: its cairn-sim arguments, spelt out (the cache key).
  auto recording_of = [&](const Case& c, long seed, std::string& sim_args) {
    sim_args = "--seed " + std::to_string(seed) + " --duration " + fmt(a.duration);
    if (c.sim_args[0] != '\0') sim_args += std::string(" ") + c.sim_args;
    std::string key = sim_args;
    for (char& ch : key) {
      if (ch == ' ') ch = '_';
    }
    return a.cache / key;
  };
  // Renders into the cache unless it is there (a `complete` file holds the command that wrote it).
  auto ensure = [&](const Case& c, long seed, double& wall_s) -> std::string {
    std::string sim_args;
    const fs::path rec = recording_of(c, seed, sim_args);
    wall_s = 0.0;
    if (!a.rerender && fs::exists(rec / "complete")) return {};
    fs::remove_all(rec, ec);
    fs::create_directories(rec.parent_path());
    std::string camera_args;
    fs::path baseline;
    if (c.camera_of_baseline) {
      // The same seed's baseline frames (rendered first by the caller): the change is on the CAN side only.
      std::string base_args;
      baseline = recording_of(kCases.front(), seed, base_args);
      camera_args = " --no-camera";
    }
    const auto t0 = std::chrono::steady_clock::now();
    const std::string cmd = (bin / "cairn-sim").string() + " rover --out " + rec.string() + " " + sim_args +
                            " --threads " + std::to_string(a.threads) + camera_args;
    std::fprintf(stderr, "generalise: render %s\n", cmd.c_str());
    if (!run(cmd, rec.string() + ".log")) return "cairn-sim failed (" + rec.string() + ".log)";
    if (c.camera_of_baseline) fs::create_directory_symlink(fs::absolute(baseline / "camera0"), rec / "camera0", ec);
    if (ec) return "cannot link the baseline's camera0: " + ec.message();
    wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::ofstream(rec / "complete") << cmd << "\n";
    return {};
  };

  std::vector<Row> rows;
  const auto bench_start = std::chrono::steady_clock::now();
  std::size_t done = 0;
  const std::size_t total = cases.size() * a.seeds.size();
  for (const long seed : a.seeds) {
    for (const Case& c : cases) {
      Row row;
      row.case_name = c.name;
      row.seed = seed;
      ++done;
      std::fprintf(stderr, "generalise: [%zu/%zu] %s seed %ld (%.0f s so far)\n", done, total, c.name, seed,
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - bench_start).count());
      double base_wall = 0.0;
      if (c.camera_of_baseline) {
        if (std::string e = ensure(kCases.front(), seed, base_wall); !e.empty()) row.error = e;
      }
      std::string sim_args;
      const fs::path rec = recording_of(c, seed, sim_args);
      if (row.error.empty()) row.error = ensure(c, seed, row.render_wall_s);
      const fs::path run_dir = work / (std::string(c.name) + "-seed" + std::to_string(seed));
      fs::create_directories(run_dir);
      if (row.error.empty()) {
        const std::string fsw = (bin / "cairn-fsw").string() + " --config " + config.string() + " --replay " +
                                rec.string() + " --telemetry 127.0.0.1:9";
        const auto t0 = std::chrono::steady_clock::now();
        if (!run(fsw + " --trajectory " + (run_dir / "slam.tum").string(), run_dir / "slam.fsw.err")) {
          row.error = "cairn-fsw failed (" + (run_dir / "slam.fsw.err").string() + ")";
        }
        row.fsw_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        // Dead reckoning feeds no camera frame to the estimator, so --trajectory has nothing to log: its poses come
        // over UDP to cairn-ground, as in the demo (tools/demo/demo.sh run_fsw).
        if (row.error.empty()) {
          const fs::path port_file = run_dir / "dr.ground.err";
          const std::string script =
              (bin / "cairn-ground").string() + " --listen 127.0.0.1:0 --tum " + (run_dir / "dr.tum").string() +
              " 2>" + port_file.string() + " >/dev/null & g=$!; port=; for i in $(seq 1 200); do port=$(sed -n "
              "'s/.*listening on 127\\.0\\.0\\.1:\\([0-9]*\\).*/\\1/p' " + port_file.string() +
              " | head -1); [ -n \"$port\" ] && break; sleep 0.05; done; [ -n \"$port\" ] || { kill $g; exit 3; }; " +
              (bin / "cairn-fsw").string() + " --config " + config.string() + " --replay " + rec.string() +
              " --telemetry 127.0.0.1:$port --dead-reckoning 2>" + (run_dir / "dr.fsw.err").string() +
              "; rc=$?; sleep 0.3; kill -INT $g; wait $g; exit $rc";
          std::ofstream(run_dir / "dr.sh") << script << "\n";
          if (!run("bash " + (run_dir / "dr.sh").string(), run_dir / "dr.log")) {
            row.error = "dead reckoning (cairn-fsw --dead-reckoning into cairn-ground) failed (" +
                        (run_dir / "dr.log").string() + ")";
          }
        }
      }
      if (row.error.empty()) {
        const Score s = score(rec / "groundtruth.tum", run_dir / "slam.tum");
        const Score d = score(rec / "groundtruth.tum", run_dir / "dr.tum");
        if (!s.ok || !d.ok) {
          row.error = "evaluation: " + (!s.ok ? s.error : d.error);
        } else {
          row.ok = true;
          row.path_m = s.path_m;
          row.ate = s.ate;
          row.final_pct = s.final_pct;
          row.dr_ate = d.ate;
          row.dr_final_pct = d.final_pct;
          row.ate_gain = s.ate > 0.0 ? d.ate / s.ate : std::numeric_limits<double>::infinity();
          row.final_gain = s.final_pct > 0.0 ? d.final_pct / s.final_pct : std::numeric_limits<double>::infinity();
          const std::string log = slurp(run_dir / "slam.fsw.err");
          row.frames_lost = field(log, "frames_lost");
          row.lost_events = field(log, "lost_events");
          row.landmarks = field(log, "landmarks_created");
          row.frames_dropped = dropped(log);
        }
      }
      if (row.ok) {
        std::fprintf(stderr, "generalise:   ATE %.3f m, final %.2f %% (DR %.3f m, %.2f %%), %.1fx, %g frames lost\n",
                     row.ate, row.final_pct, row.dr_ate, row.dr_final_pct, row.ate_gain, row.frames_lost);
      } else {
        std::fprintf(stderr, "generalise:   FAILED: %s\n", row.error.c_str());
      }
      rows.push_back(row);
    }
  }

  // ---- tables ----
  std::printf("generalise: %zu seeds x %zu cases, %.0f-s drives (cairn-sim rover --duration), config/rover.yaml, "
              "cairn-fsw fast replay; SE(3)-aligned ATE and final error, dead reckoning = cairn-fsw --dead-reckoning\n\n",
              a.seeds.size(), cases.size(), a.duration);
  std::printf("| case | seed | path m | ATE m | final %% | DR ATE m | DR final %% | ATE gain | final gain | frames lost | "
              "dropped | lost events |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Row& r : rows) {
    if (!r.ok) {
      std::printf("| %s | %ld | failed: %s |||||||||\n", r.case_name.c_str(), r.seed, r.error.c_str());
      continue;
    }
    std::printf("| %s | %ld | %.1f | %.3f | %.2f | %.3f | %.2f | %.1fx | %.1fx | %g | %g | %g |\n", r.case_name.c_str(),
                r.seed, r.path_m, r.ate, r.final_pct, r.dr_ate, r.dr_final_pct, r.ate_gain, r.final_gain, r.frames_lost,
                r.frames_dropped, r.lost_events);
    nlohmann::json j = {{"case", r.case_name}, {"seed", r.seed},           {"path_m", r.path_m},
                        {"ate_rmse_m", r.ate}, {"final_error_pct", r.final_pct}, {"dr_ate_rmse_m", r.dr_ate},
                        {"dr_final_error_pct", r.dr_final_pct}, {"ate_gain_over_dr", r.ate_gain},
                        {"final_gain_over_dr", r.final_gain}, {"frames_lost", r.frames_lost},
                        {"frames_dropped", r.frames_dropped}, {"lost_events", r.lost_events},
                        {"landmarks_created", r.landmarks}, {"fsw_wall_s", r.fsw_wall_s},
                        {"render_wall_s", r.render_wall_s}};
    report.row(j);
  }
  std::printf("\nper case (over the seeds): mean and worst\n\n| case | runs | ATE m mean / worst | final %% mean / worst | "
              "DR final %% mean | ATE gain worst | final gain worst | frames lost max | within 1 %% and 2x |\n"
              "|---|---|---|---|---|---|---|---|---|\n");
  double worst_final = 0.0, worst_gain = std::numeric_limits<double>::infinity();
  double worst_final_gain = std::numeric_limits<double>::infinity();
  std::size_t failed = 0, met = 0;
  for (const Case& c : cases) {
    double ate_sum = 0.0, ate_max = 0.0, fin_sum = 0.0, fin_max = 0.0, dr_sum = 0.0, lost_max = 0.0;
    double gain_min = std::numeric_limits<double>::infinity(), fgain_min = gain_min;
    int n = 0, ok_targets = 0;
    for (const Row& r : rows) {
      if (r.case_name != c.name) continue;
      if (!r.ok) {
        ++failed;
        continue;
      }
      ++n;
      ate_sum += r.ate;
      ate_max = std::max(ate_max, r.ate);
      fin_sum += r.final_pct;
      fin_max = std::max(fin_max, r.final_pct);
      dr_sum += r.dr_final_pct;
      gain_min = std::min(gain_min, r.ate_gain);
      fgain_min = std::min(fgain_min, r.final_gain);
      lost_max = std::max(lost_max, r.frames_lost);
      if (r.final_pct <= 1.0 && r.ate_gain >= 2.0 && r.final_gain >= 2.0) ++ok_targets;
    }
    if (n == 0) continue;
    met += static_cast<std::size_t>(ok_targets);
    worst_final = std::max(worst_final, fin_max);
    worst_gain = std::min(worst_gain, gain_min);
    worst_final_gain = std::min(worst_final_gain, fgain_min);
    std::printf("| %s | %d | %.3f / %.3f | %.2f / %.2f | %.2f | %.1fx | %.1fx | %g | %d of %d |\n", c.name, n, ate_sum / n,
                ate_max, fin_sum / n, fin_max, dr_sum / n, gain_min, fgain_min, lost_max, ok_targets, n);
    const std::string k = std::string("case_") + c.name;
    report.metric(k + "_worst_final_error_pct", fin_max);
    report.metric(k + "_mean_final_error_pct", fin_sum / n);
    report.metric(k + "_worst_ate_gain_over_dr", gain_min);
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - bench_start).count();
  std::printf("\nworst final error %.2f %% (target <= 1 %%), worst ATE gain over DR %.2fx, worst final-error gain %.2fx "
              "(target >= 2x); %zu of %zu runs meet both; %zu failed; %.0f s wall\n",
              worst_final, worst_gain, worst_final_gain, met, rows.size(), failed, wall);
  report.metric("rendered_worst_final_error_pct", worst_final);
  report.metric("rendered_worst_gain_over_dr", std::isfinite(worst_gain) ? worst_gain : 0.0);
  report.metric("rendered_worst_final_gain_over_dr", std::isfinite(worst_final_gain) ? worst_final_gain : 0.0);
  report.metric("runs", static_cast<double>(rows.size()));
  report.metric("runs_failed", static_cast<double>(failed));
  report.metric("runs_meeting_targets", static_cast<double>(met));
  report.metric("duration_s", a.duration);
  report.metric("seeds", static_cast<double>(a.seeds.size()));
  report.metric("wall_s", wall);
  if (!report.write()) return 1;
  return failed > 0 ? 1 : 0;
}
