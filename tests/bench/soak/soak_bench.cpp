// cairn-bench-soak [--duration SECONDS] [--short] [--recording DIR] [--json PATH] [--commit SHA]
//
// The soak: the flight software (all five tasks, the executive, the integrity monitor) replays a recording
// in fast mode over and over until `--duration` seconds of simulated driving have passed (default 3600; --short:
// 120), then reports:
//   - RSS at the start (after init), every simulated 5 minutes, and at the end: it must stay flat. The memory is
//     locked first and the configured stack pre-faulted (as cairn-fsw's real-time setup does on the rover), so
//     RSS counts every page the process maps, touched or not; without the lock (not permitted) the bench says so and RSS grows while the
//     map first touches its preallocated storage, which is not allocation;
//   - heap allocations after init, counted by the allocation guard armed around every step of the flight loop
//     (re-opening the recording at the start of each loop is the harness's work, not flight code, and is left
//     out: a rover does not loop);
//   - wall-time percentiles of the minor frames, all of them and per kind of frame (the set of tasks the schedule
//     runs in it: with the default schedule the odd frames are can_rx + estimate, the even ones can_rx +
//     camera_rx + telemetry, every 100th health too). The executive runs on the logical clock (a fast replay: its
//     own task times are 0), so the bench times each frame itself; on a loaded host the wall times include
//     preemption;
//   - the estimator's and the integrity monitor's health at the end.
// The recording: build/sim/default when present (the simulator's default drive), else a 20 s recording written
// by the integration tests' generator. Each loop is offset in time so the timeline only moves forward; the
// rover "jumps" back to the start of the route at each loop, which the estimator sees as a new stretch of drive.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>

#include "cairn/app/flight_software.hpp"
#include "cairn/app/fsw_config.hpp"
#include "cairn/bench/bench_report.hpp"
#include "cairn/exec/realtime.hpp"
#include "cairn/replay/recording.hpp"
#include "cairn/replay/replay_camera.hpp"
#include "cairn/replay/replay_can_bus.hpp"
#include "cairn/replay/replay_clock.hpp"
#include "cairn/test/alloc_guard.hpp"
#include "cairn/udp/udp_link.hpp"
#include "test_recording.hpp"

namespace {

namespace fs = std::filesystem;
using namespace cairn;

std::int64_t wall_ns() noexcept {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Resident set size (or, with vm_size, the mapped size) in KiB, from /proc/self/statm (no stdio: nothing
// allocates).
long rss_kib(bool vm_size = false) noexcept {
  const int fd = ::open("/proc/self/statm", O_RDONLY);
  if (fd < 0) return -1;
  char buf[128] = {};
  const ssize_t n = ::read(fd, buf, sizeof buf - 1);
  ::close(fd);
  if (n <= 0) return -1;
  long size = 0, resident = 0;
  if (std::sscanf(buf, "%ld %ld", &size, &resident) != 2) return -1;
  return (vm_size ? size : resident) * (sysconf(_SC_PAGESIZE) / 1024);
}

// A replay CAN bus and camera that start the recording over with a time offset (a new loop).
class LoopCan final : public hal::CanBus {
 public:
  LoopCan(hal::Clock& clock, std::string log) : clock_(clock), log_(std::move(log)) {}
  Status reopen(Duration offset) {
    if (inner_) add(inner_->counters());
    inner_ = std::make_unique<replay::ReplayCanBus>(clock_);
    replay::ReplayCanConfig c;
    c.log_path = log_;
    c.time_offset = offset;
    return inner_->open(c);
  }
  [[nodiscard]] bool finished() const noexcept { return inner_->finished(); }
  Status receive(std::span<hal::CanFrame> out, std::size_t& count) noexcept override { return inner_->receive(out, count); }
  Status send(const hal::CanFrame& f) noexcept override { return inner_->send(f); }
  Status set_filters(std::span<const hal::CanFilter> f) noexcept override { return inner_->set_filters(f); }
  hal::CanBusState state() const noexcept override { return inner_->state(); }
  hal::CanBusCounters counters() const noexcept override {
    hal::CanBusCounters c = inner_->counters();
    c.frames_received += done_.frames_received;
    c.error_frames += done_.error_frames;
    c.rx_overflows += done_.rx_overflows;
    c.malformed += done_.malformed;
    return c;
  }

 private:
  void add(const hal::CanBusCounters& c) {
    done_.frames_received += c.frames_received;
    done_.error_frames += c.error_frames;
    done_.rx_overflows += c.rx_overflows;
    done_.malformed += c.malformed;
  }
  hal::Clock& clock_;
  std::string log_;
  std::unique_ptr<replay::ReplayCanBus> inner_;
  hal::CanBusCounters done_{};
};

class LoopCamera final : public hal::Camera {
 public:
  LoopCamera(hal::Clock& clock, std::string dir, const app::FswConfig& c) : clock_(clock), dir_(std::move(dir)), config_(c) {}
  Status reopen(Duration offset) {
    if (inner_) {
      const hal::CameraCounters c = inner_->counters();
      done_.frames += c.frames;
      done_.drops += c.drops;
      done_.incomplete += c.incomplete;
    }
    inner_ = std::make_unique<replay::ReplayCamera>(clock_);
    replay::ReplayCameraConfig cc;
    cc.directory = dir_;
    cc.pool_size = config_.camera.pool_slots;
    cc.max_width = config_.camera.width;
    cc.max_height = config_.camera.height;
    cc.time_offset = offset;
    if (const Status s = inner_->open(cc); !ok(s)) return s;
    return started_ ? inner_->start() : Status::kOk;
  }
  [[nodiscard]] bool finished() const noexcept { return inner_->finished(); }
  Status start() noexcept override {
    started_ = true;
    return inner_->start();
  }
  Status stop() noexcept override { return inner_->stop(); }
  Status acquire_latest(hal::CameraFrame& out) noexcept override { return inner_->acquire_latest(out); }
  Status release(std::uint32_t handle) noexcept override { return inner_->release(handle); }
  hal::CameraCounters counters() const noexcept override {
    hal::CameraCounters c = inner_->counters();
    c.frames += done_.frames;
    c.drops += done_.drops;
    c.incomplete += done_.incomplete;
    return c;
  }

 private:
  hal::Clock& clock_;
  std::string dir_;
  const app::FswConfig& config_;
  std::unique_ptr<replay::ReplayCamera> inner_;
  hal::CameraCounters done_{};
  bool started_ = false;
};

// Log-spaced histogram of durations from 1 µs to 10 s (fixed memory).
class Histogram {
 public:
  static constexpr int kBins = 280;  // 40 per decade, 7 decades
  void add(std::int64_t ns) noexcept {
    const double us = std::max(1.0, static_cast<double>(ns) / 1e3);
    const int b = std::min(kBins - 1, static_cast<int>(std::floor(std::log10(us) * 40.0)));
    ++bins_[static_cast<std::size_t>(b)];
    ++count_;
    max_ = std::max(max_, ns);
  }
  // The upper edge of the bin holding the p-quantile, µs.
  [[nodiscard]] double quantile_us(double p) const noexcept {
    const auto target = static_cast<std::uint64_t>(std::ceil(p * static_cast<double>(count_)));
    std::uint64_t seen = 0;
    for (int b = 0; b < kBins; ++b) {
      seen += bins_[static_cast<std::size_t>(b)];
      if (seen >= target && seen > 0) return std::min(std::pow(10.0, (b + 1) / 40.0), max_us());
    }
    return 0.0;
  }
  [[nodiscard]] double max_us() const noexcept { return static_cast<double>(max_) / 1e3; }
  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }

 private:
  std::array<std::uint64_t, kBins> bins_{};
  std::uint64_t count_ = 0;
  std::int64_t max_ = 0;
};

int fail(const std::string& m) {
  std::fprintf(stderr, "cairn-bench-soak: %s\n", m.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  bench::BenchReport report("soak", argc, argv);
  double duration_s = 3600.0;
  std::string recording;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--short") {
      duration_s = 120.0;
    } else if (a == "--duration" && i + 1 < argc) {
      duration_s = std::atof(argv[++i]);
    } else if (a == "--recording" && i + 1 < argc) {
      recording = argv[++i];
    } else {
      return fail("usage: cairn-bench-soak [--duration SECONDS] [--short] [--recording DIR] [--json PATH]");
    }
  }
  if (!(duration_s > 0.0)) return fail("--duration must be positive");
  fs::path tmp;
  if (recording.empty()) {
    const fs::path sim = fs::path(CAIRN_SOURCE_DIR) / "build" / "sim" / "default";
    if (fs::exists(sim / "can.log")) {
      recording = sim.string();
    } else {
      tmp = fs::temp_directory_path() / ("cairn_soak_" + std::to_string(getpid()));
      test::TestRecordingOptions o;
      o.duration_s = 20.0;
      o.camera_rate_hz = 5.0;
      if (const std::string e = test::write_test_recording(tmp, o); !e.empty()) return fail(e);
      recording = tmp.string();
    }
  }
  app::FswConfig config;
  std::string error;
  if (!app::load_fsw_config((fs::path(CAIRN_SOURCE_DIR) / "config" / "rover.yaml").string(), config, error)) {
    return fail(error);
  }
  // The memory half of cairn-fsw's real-time setup (config/rover.yaml `realtime`): lock, then pre-fault the stack.
  // A stack pre-fault too small for the flight code's deepest frame shows here as RSS and mapped-size growth.
  const exec::RealtimeStepResult locked = exec::lock_memory();
  if (!ok(locked.status)) std::fprintf(stderr, "cairn-bench-soak: warning: %s\n", locked.message.data());
  const exec::RealtimeStepResult stack = exec::prefault_stack(config.realtime.prefault_stack_bytes);
  if (!ok(stack.status)) std::fprintf(stderr, "cairn-bench-soak: warning: %s\n", stack.message.data());
  const Result<Timestamp> start = replay::recording_start(recording);
  if (!start.ok()) return fail(recording + ": not a recording");
  std::fprintf(stderr, "cairn-bench-soak: %s, %.0f s of simulated driving\n", recording.c_str(), duration_s);

  replay::ReplayClock logical(replay::ReplayClockMode::kFast, start.value());
  LoopCan can(logical, (fs::path(recording) / replay::kCanLog).string());
  LoopCamera camera(logical, (fs::path(recording) / replay::kCameraDir).string(), config);
  if (!ok(can.reopen(Duration{})) || !ok(camera.reopen(Duration{}))) return fail(recording + ": cannot open");
  udp::UdpLink link;
  udp::UdpConfig uc;
  uc.destination = "127.0.0.1:9";  // nobody listens: every send is a counted failure, the same work
  if (!ok(link.open(uc))) return fail("cannot open a UDP socket");
  auto flight = std::make_unique<app::FlightSoftware>();
  app::FlightHal hal{&logical, &can, &camera, &link, nullptr};
  if (!ok(flight->init(config, hal, app::FlightOptions{}, error))) return fail(error);
  if (!ok(flight->start(error))) return fail(error);

  if (!test::alloc_guard_active()) return fail("the allocation guard is not active: heap use could not be counted");
  const long rss_start = rss_kib();
  const long vm_start = rss_kib(true);
  long vm_loop_start = vm_start;
  long flight_growth_kib = 0;  // mapped-size growth inside the loops, summed
  report.row({{"sim_s", 0.0}, {"rss_kib", rss_start}});
  Histogram frames;
  // Frames by the set of tasks due in them (a bit per task, the schedule's divisor and offset).
  constexpr int kKinds = 8;
  std::array<std::uint32_t, kKinds> kind_mask{};
  std::array<Histogram, kKinds> kind_hist{};
  int kinds = 0;
  std::uint64_t minor = 0;
  std::uint64_t heap = 0;
  Duration loop_length{};
  int loops = 1;
  double next_rss_s = 300.0;
  const std::int64_t wall_start = wall_ns();
  const Timestamp t0 = logical.now();
  for (;;) {
    const std::int64_t a = wall_ns();
    test::alloc_guard_arm();
    const Status s = flight->step();
    test::alloc_guard_disarm();
    const std::int64_t took = wall_ns() - a;
    frames.add(took);
    std::uint32_t mask = 0;
    for (std::size_t i = 0; i < app::kTaskCount; ++i) {
      const exec::TaskSpec& t = config.tasks[i];
      if (minor % t.divisor == t.offset) mask |= 1U << i;
    }
    ++minor;
    int k = 0;
    while (k < kinds && kind_mask[static_cast<std::size_t>(k)] != mask) ++k;
    if (k == kinds && kinds < kKinds) kind_mask[static_cast<std::size_t>(kinds++)] = mask;
    if (k < kKinds) kind_hist[static_cast<std::size_t>(k)].add(took);
    heap += test::alloc_guard_counts().allocations;
    if (!ok(s)) return fail(std::string("step: ") + to_string(s));
    const double sim = (logical.now() - t0).seconds_f();
    if (sim >= next_rss_s) {
      report.row({{"sim_s", sim}, {"rss_kib", rss_kib()}, {"heap_allocations", heap}});
      std::fprintf(stderr, "cairn-bench-soak: %6.0f s simulated, loop %d, RSS %ld KiB, %llu heap allocations\n", sim,
                   loops, rss_kib(), static_cast<unsigned long long>(heap));
      next_rss_s += 300.0;
    }
    if (sim >= duration_s) break;
    if (can.finished() && camera.finished()) {
      if (loop_length.ns == 0) {
        // One loop: the recording's span plus a 100 ms gap, a whole number of minor frames.
        const std::int64_t frame = config.executive.minor_frame.ns;
        loop_length = Duration{((logical.now() - t0).ns + 100'000'000 + frame - 1) / frame * frame};
      }
      const Duration offset{loop_length.ns * loops};
      // Growth while the flight software ran this loop; the harness's re-open (it allocates) is left out.
      flight_growth_kib += rss_kib(true) - vm_loop_start;
      if (!ok(can.reopen(offset)) || !ok(camera.reopen(offset))) return fail("cannot re-open the recording");
      vm_loop_start = rss_kib(true);
      ++loops;
    }
  }
  // Memory at the end of the flight loop, before the harness winds down and reports.
  const long rss_end = rss_kib();
  const long vm_end = rss_kib(true);
  flight_growth_kib += vm_end - vm_loop_start;
  flight->end_of_input();
  test::alloc_guard_arm();
  for (int i = 0; i < 1000 && !flight->drained(); ++i) (void)flight->step();
  flight->send_final_telemetry();
  test::alloc_guard_disarm();
  heap += test::alloc_guard_counts().allocations;
  const double wall_s = static_cast<double>(wall_ns() - wall_start) / 1e9;
  const double sim_s = (logical.now() - t0).seconds_f();
  report.row({{"sim_s", sim_s}, {"rss_kib", rss_end}, {"heap_allocations", heap}});
  if (!tmp.empty()) fs::remove_all(tmp);

  const app::FlightSummary sum = flight->summary();
  const exec::ExecutiveHealth& eh = flight->executive().health();
  const estimation::EstimatorHealth& est = flight->slam().estimator().health();
  const integrity::IntegrityCounters& ic = flight->integrity().counters();
  report.metric("simulated_s", sim_s);
  report.metric("wall_s", wall_s);
  report.metric("speedup", sim_s / wall_s);
  report.metric("loops", loops);
  report.metric("rss_start_kib", static_cast<double>(rss_start));
  report.metric("rss_end_kib", static_cast<double>(rss_end));
  report.metric("rss_growth_kib", static_cast<double>(rss_end - rss_start));
  report.metric("memory_locked", ok(locked.status) ? 1.0 : 0.0);
  report.metric("vm_size_growth_kib", static_cast<double>(vm_end - vm_start));
  report.metric("flight_vm_size_growth_kib", static_cast<double>(flight_growth_kib));
  report.metric("heap_allocations_after_init", static_cast<double>(heap));
  report.metric("frames", static_cast<double>(frames.count()));
  report.metric("frame_p50_us", frames.quantile_us(0.5));
  report.metric("frame_p99_us", frames.quantile_us(0.99));
  report.metric("frame_p999_us", frames.quantile_us(0.999));
  report.metric("frame_max_us", frames.max_us());
  report.metric("camera_frames", static_cast<double>(sum.camera_frames));
  report.metric("frames_estimated", static_cast<double>(sum.frames_processed));
  report.metric("frames_dropped", static_cast<double>(sum.frames_dropped));
  report.metric("can_frames", static_cast<double>(sum.can_frames));
  report.metric("overruns", static_cast<double>(sum.overruns));
  report.metric("slips", static_cast<double>(sum.slips));
  report.metric("estimator_faults", static_cast<double>(est.faults));
  report.metric("nis_mean", est.nis_mean);
  report.metric("integrity_divergences", static_cast<double>(ic.divergences));
  report.metric("integrity_resets", static_cast<double>(ic.resets));
  report.metric("landmarks_end", static_cast<double>(flight->slam().estimator().landmarks().size()));
  std::printf("soak: %.0f s simulated in %.1f s wall (%.1fx), %d loops of %s\n", sim_s, wall_s, sim_s / wall_s, loops,
              recording.c_str());
  std::printf("  RSS %ld KiB after init, %ld KiB at the end (%+ld KiB, memory %s; mapped size %+ld KiB, of which "
              "%+ld KiB while the flight software ran and the rest in the harness's re-opens); %llu heap allocations "
              "after init\n",
              rss_start, rss_end, rss_end - rss_start, ok(locked.status) ? "locked" : "NOT locked", vm_end - vm_start,
              flight_growth_kib, static_cast<unsigned long long>(heap));
  std::printf("  minor frames: %llu, wall time p50 %.0f us, p99 %.0f us, p99.9 %.0f us, max %.0f us (bins of 6%%)\n",
              static_cast<unsigned long long>(frames.count()), frames.quantile_us(0.5), frames.quantile_us(0.99),
              frames.quantile_us(0.999), frames.max_us());
  (void)eh;
  for (int k = 0; k < kinds; ++k) {
    std::string names;
    for (std::size_t i = 0; i < app::kTaskCount; ++i) {
      if ((kind_mask[static_cast<std::size_t>(k)] & (1U << i)) != 0) names += std::string(names.empty() ? "" : "+") + app::kTaskNames[i];
    }
    const Histogram& h = kind_hist[static_cast<std::size_t>(k)];
    std::printf("  frames %-36s %8llu  p50 %7.0f us  p99 %7.0f us  p99.9 %7.0f us  max %7.0f us\n", names.c_str(),
                static_cast<unsigned long long>(h.count()), h.quantile_us(0.5), h.quantile_us(0.99),
                h.quantile_us(0.999), h.max_us());
    report.metric("frames_" + names + "_p50_us", h.quantile_us(0.5));
    report.metric("frames_" + names + "_p99_us", h.quantile_us(0.99));
    report.metric("frames_" + names + "_max_us", h.max_us());
  }
  std::printf("  camera frames %llu (%llu estimated, %llu dropped), CAN frames %llu, overruns %llu, slips %llu\n",
              static_cast<unsigned long long>(sum.camera_frames), static_cast<unsigned long long>(sum.frames_processed),
              static_cast<unsigned long long>(sum.frames_dropped), static_cast<unsigned long long>(sum.can_frames),
              static_cast<unsigned long long>(sum.overruns), static_cast<unsigned long long>(sum.slips));
  std::printf("  estimator: %d landmarks at the end, NIS/dof mean %.3f, %llu faults; integrity: %llu divergences, "
              "%llu resets\n",
              flight->slam().estimator().landmarks().size(), est.nis_mean, static_cast<unsigned long long>(est.faults),
              static_cast<unsigned long long>(ic.divergences), static_cast<unsigned long long>(ic.resets));
  if (!report.write()) return 1;
  return heap == 0 ? 0 : 2;
}
