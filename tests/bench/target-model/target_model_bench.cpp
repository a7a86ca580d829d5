// cairn-bench-target-model (README.md): cairn-fsw in fast replay under callgrind, one profile dump after every
// run of every flight task, so the instructions of each run; then the time those instructions take on a
// Cortex-A72 at a stated clock and IPC, against each task's budget in the configuration.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "cairn/app/fsw_config.hpp"
#include "cairn/bench/bench_report.hpp"
#include "target_model.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;
namespace tm = cairn::bench::target_model;

fs::path self_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path(".") : exe.parent_path();
}

std::string find_in_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "/usr/bin:/bin");
  std::string d;
  while (std::getline(dirs, d, ':')) {
    const fs::path p = fs::path(d) / name;
    if (access(p.c_str(), X_OK) == 0) return p.string();
  }
  return {};
}

int run_child(const std::vector<std::string>& argv, const fs::path& out, const fs::path& err) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return -1;
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The configuration with `features.simd` set to `simd`, beside copies of the files it names (paths in it are
// relative to its own folder). Empty on failure.
fs::path config_with_simd(const fs::path& config, const std::string& simd, const fs::path& dir) {
  fs::create_directories(dir);
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(config.parent_path(), ec)) {
    if (e.is_regular_file()) fs::copy_file(e.path(), dir / e.path().filename(), fs::copy_options::overwrite_existing, ec);
  }
  const std::string text = read_text(config);
  // The `simd:` key of the features section (two-space indent); the only such key in the file.
  const std::regex key(R"((\n  simd:[ \t]*)[A-Za-z0-9_]+)");
  if (!std::regex_search(text, key)) return {};
  const fs::path out = dir / config.filename();
  std::ofstream(out) << std::regex_replace(text, key, "$1" + simd);
  return out;
}

// A UDP port nobody reads: cairn-fsw's telemetry goes there (the kernel drops what overflows, no send fails).
struct Sink {
  int fd = -1;
  int port = 0;
  Sink() {
    fd = socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof a;
    if (fd >= 0 && bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
        getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0) {
      port = ntohs(a.sin_port);
    }
  }
  ~Sink() {
    if (fd >= 0) close(fd);
  }
};

struct Variant {
  std::string name;       // "auto", "sse2" or "scalar": the features.simd value it runs with
  std::string prefix;     // of the JSON keys
  std::vector<tm::TaskCost> costs;
  double wall_s = 0.0;
  std::string fsw_done;   // cairn-fsw's "done:" line
};

// One callgrind run; false with a message on failure.
bool measure(const std::string& valgrind, const fs::path& fsw, const fs::path& config, const fs::path& recording,
             double seconds, const fs::path& dir, const cairn::app::FswConfig& fsw_config, const tm::TargetCpu& cpu,
             Variant& v) {
  fs::create_directories(dir);
  Sink sink;
  std::vector<std::string> args{valgrind};
  for (std::string& o : tm::callgrind_options((dir / "callgrind.out").string())) args.push_back(std::move(o));
  args.insert(args.end(), {fsw.string(), "--config", config.string(), "--replay", recording.string(), "--max-duration",
                           std::to_string(seconds), "--telemetry", "127.0.0.1:" + std::to_string(sink.port)});
  std::printf("  [%s] %s ... ", v.name.c_str(), "valgrind --tool=callgrind cairn-fsw --replay");
  std::fflush(stdout);
  const auto t0 = std::chrono::steady_clock::now();
  const int rc = run_child(args, dir / "fsw.out", dir / "fsw.err");
  v.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%.0f s\n", v.wall_s);
  const std::string err = read_text(dir / "fsw.err");
  if (rc != 0) {
    std::fprintf(stderr, "target-model: valgrind cairn-fsw exited with %d:\n%s\n", rc, err.c_str());
    return false;
  }
  const std::size_t done = err.find("cairn-fsw: done:");
  if (done != std::string::npos) v.fsw_done = err.substr(done, err.find('\n', done) - done);

  std::map<std::string, std::vector<double>, std::less<>> runs;
  std::size_t unreadable = 0;
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    if (e.path().filename().string().rfind("callgrind.out", 0) != 0) continue;
    std::ifstream in(e.path());
    const std::optional<tm::CallgrindDump> d = tm::parse_callgrind_dump(in);
    if (!d) {
      ++unreadable;
      continue;
    }
    const std::string_view task = tm::task_of_trigger(d->trigger);
    if (!task.empty()) runs[std::string(task)].push_back(static_cast<double>(d->instructions));
  }
  if (unreadable > 0) {
    std::fprintf(stderr, "target-model: %zu callgrind dumps could not be read\n", unreadable);
    return false;
  }
  for (std::size_t i = 0; i < cairn::app::kTaskCount; ++i) {
    const cairn::exec::TaskSpec& spec = fsw_config.tasks[i];
    const auto it = runs.find(std::string_view(spec.name));
    if (it == runs.end() || it->second.empty()) {
      std::fprintf(stderr, "target-model: no run of task %s was counted (is its run() in target_model.cpp's table?)\n",
                   spec.name);
      return false;
    }
    v.costs.push_back(tm::task_cost(spec.name, it->second, spec.budget.seconds_f() * 1e3, cpu));
  }
  std::error_code ec;
  fs::remove_all(dir, ec);  // thousands of dumps
  return true;
}

void print_table(const Variant& v, const tm::TargetCpu& cpu) {
  std::printf("\n  features.simd: %s  (A72 at %.2f GHz, IPC %.2f)\n", v.name.c_str(), cpu.clock_ghz, cpu.ipc);
  std::printf("  %-10s %6s %12s %12s %12s %10s %10s %9s %9s\n", "task", "runs", "instr p50", "instr p99", "instr max",
              "A72 p99", "A72 max", "budget", "headroom");
  for (const tm::TaskCost& c : v.costs) {
    std::printf("  %-10s %6d %12.0f %12.0f %12.0f %7.3f ms %7.3f ms %6.2f ms %8.1f %%\n", c.task.c_str(),
                c.instructions.samples, c.instructions.p50, c.instructions.p99, c.instructions.max, c.p99_ms, c.max_ms,
                c.budget_ms, 100.0 * c.headroom);
  }
  std::printf("  worst headroom %.1f %% (target: at least 30 %% for every task)\n", 100.0 * tm::worst_headroom(v.costs));
  if (!v.fsw_done.empty()) std::printf("  %s\n", v.fsw_done.c_str());
}

void report_variant(cairn::bench::BenchReport& report, const Variant& v) {
  const std::string& p = v.prefix;
  report.metric(p + "a72_worst_task_headroom", tm::worst_headroom(v.costs));
  for (const tm::TaskCost& c : v.costs) {
    report.metric(p + "a72_task_" + c.task + "_p99_ms", c.p99_ms);
    report.metric(p + "a72_task_" + c.task + "_max_ms", c.max_ms);
    report.metric(p + "a72_task_" + c.task + "_headroom", c.headroom);
    report.metric(p + "task_" + c.task + "_instructions_p50", c.instructions.p50);
    report.metric(p + "task_" + c.task + "_instructions_p99", c.instructions.p99);
    report.metric(p + "task_" + c.task + "_instructions_max", c.instructions.max);
    report.metric(p + "task_" + c.task + "_runs", c.instructions.samples);
    report.row({{"simd", v.name}, {"task", c.task}, {"runs", c.instructions.samples},
                {"instructions_p50", c.instructions.p50}, {"instructions_p99", c.instructions.p99},
                {"instructions_max", c.instructions.max}, {"a72_p99_ms", c.p99_ms}, {"a72_max_ms", c.max_ms},
                {"budget_ms", c.budget_ms}, {"headroom", c.headroom}});
  }
  report.metric(p + "callgrind_wall_s", v.wall_s);
}

}  // namespace

int main(int argc, char** argv) {
  cairn::bench::BenchReport report("target-model", argc, argv);
  const fs::path root = CAIRN_SOURCE_DIR;
  fs::path recording = root / "build" / "sim" / "default";
  fs::path config = root / "config" / "rover.yaml";
  fs::path bin = self_dir();
  double seconds = 40.0;
  tm::TargetCpu cpu;
  bool scalar = true;
  bool sse2 = true;
  for (int i = 1; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (std::strcmp(argv[i], "--recording") == 0 && has_value) {
      recording = argv[++i];
    } else if (std::strcmp(argv[i], "--config") == 0 && has_value) {
      config = argv[++i];
    } else if (std::strcmp(argv[i], "--bin") == 0 && has_value) {
      bin = argv[++i];
    } else if (std::strcmp(argv[i], "--seconds") == 0 && has_value) {
      seconds = std::max(1.0, std::atof(argv[++i]));
    } else if (std::strcmp(argv[i], "--clock-ghz") == 0 && has_value) {
      cpu.clock_ghz = std::atof(argv[++i]);
    } else if (std::strcmp(argv[i], "--ipc") == 0 && has_value) {
      cpu.ipc = std::atof(argv[++i]);
    } else if (std::strcmp(argv[i], "--no-scalar") == 0) {
      scalar = false;
    } else if (std::strcmp(argv[i], "--no-sse2") == 0) {
      sse2 = false;
    } else {
      std::fprintf(stderr,
                   "usage: cairn-bench-target-model [--recording DIR] [--config FILE] [--bin DIR] [--seconds S] "
                   "[--clock-ghz F] [--ipc F] [--no-sse2] [--no-scalar] [--json PATH]\n");
      return 2;
    }
  }
  if (!(cpu.clock_ghz > 0.0) || !(cpu.ipc > 0.0)) {
    std::fprintf(stderr, "target-model: --clock-ghz and --ipc must be positive\n");
    return 2;
  }
  const std::string valgrind = find_in_path("valgrind");
  if (valgrind.empty()) {
    std::fprintf(stderr, "target-model: valgrind is not installed (toolchain/run setup installs it)\n");
    return 1;
  }
  const fs::path fsw = bin / "cairn-fsw";
  if (access(fsw.c_str(), X_OK) != 0) {
    std::fprintf(stderr, "target-model: %s is not built\n", fsw.c_str());
    return 1;
  }
  std::error_code ec;
  if (!fs::is_regular_file(recording / "can.log", ec) || !fs::is_directory(recording / "camera0", ec)) {
    std::fprintf(stderr,
                 "target-model: %s is not a recording (render the default drive with `toolchain/run demo`, or give "
                 "--recording DIR)\n",
                 recording.c_str());
    return 1;
  }
  cairn::app::FswConfig fsw_config;
  std::string error;
  if (!cairn::app::load_fsw_config(config.string(), fsw_config, error)) {
    std::fprintf(stderr, "target-model: %s\n", error.c_str());
    return 1;
  }
  const double rate_hz = 15.0;  // the default drive's camera (recording.yaml); only for the printed frame count
  std::printf("target model: cairn-fsw --replay %s, the first %.0f s of the drive (about %.0f camera frames at %.0f "
              "fps), config %s\n",
              recording.c_str(), seconds, seconds * rate_hz, rate_hz, config.c_str());
  std::printf("  callgrind counts the x86-64 instructions of each task's run() (replay drivers' reads left out)\n");

  const fs::path work = fs::temp_directory_path() / ("cairn-bench-target-model-" + std::to_string(getpid()));
  struct RemoveOnExit {
    fs::path path;
    ~RemoveOnExit() {
      std::error_code e;
      fs::remove_all(path, e);
    }
  } remove_work{work};

  std::vector<Variant> variants;
  variants.push_back(Variant{"auto", "", {}, 0.0, {}});
  // SSE2's 16-byte lanes are the rover's NEON width: the closer proxy for camera_rx on the rover.
  if (sse2) variants.push_back(Variant{"sse2", "sse2_", {}, 0.0, {}});
  if (scalar) variants.push_back(Variant{"scalar", "scalar_", {}, 0.0, {}});
  for (Variant& v : variants) {
    fs::path cfg = config;
    if (v.name != "auto") {
      cfg = config_with_simd(config, v.name, work / ("config-" + v.name));
      if (cfg.empty()) {
        std::fprintf(stderr, "target-model: %s has no features.simd key to set\n", config.c_str());
        return 1;
      }
    }
    if (!measure(valgrind, fsw, cfg, recording, seconds, work / ("dumps-" + v.name), fsw_config, cpu, v)) return 1;
    print_table(v, cpu);
    report_variant(report, v);
  }
  report.metric("a72_clock_ghz", cpu.clock_ghz);
  report.metric("a72_ipc", cpu.ipc);
  report.metric("replay_seconds", seconds);
  report.metric("headroom_target", 0.30);
  return report.write() ? 0 : 1;
}
