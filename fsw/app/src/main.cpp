// cairn-fsw --config FILE [--replay DIR] [--realtime] [--telemetry ADDR:PORT] [--mavlink ADDR:PORT]
//           [--dead-reckoning] [--map-out FILE] [--trajectory FILE] [--max-duration S] [--faults FILE]
//
// The flight program: reads the configuration, builds the HAL (replay drivers with --replay, the real drivers
// otherwise), wires the tasks into the cyclic executive (flight_software.hpp) and runs until the recording is
// exhausted, --max-duration passes, or SIGINT/SIGTERM. Exit codes: 0 normal end, 1 start-up failure (config,
// recording, driver), 2 bad arguments, 3 the run ended on a clock failure.
#include <signal.h>
#include <sys/stat.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cairn/app/fault_config.hpp"
#include "cairn/fault/fault_link.hpp"
#include "cairn/app/flight_software.hpp"
#include "cairn/app/fsw_config.hpp"
#include "cairn/app/heap_counter.hpp"
#include "cairn/clock/monotonic_clock.hpp"
#include "cairn/exec/realtime.hpp"
#include "cairn/gpiod/gpiod_gpio.hpp"
#include "cairn/replay/recording.hpp"
#include "cairn/replay/replay_camera.hpp"
#include "cairn/replay/replay_can_bus.hpp"
#include "cairn/replay/replay_clock.hpp"
#include "cairn/socketcan/socketcan_bus.hpp"
#include "cairn/udp/udp_link.hpp"
#include "cairn/v4l2/v4l2_camera.hpp"
#if CAIRN_HAVE_ARAVIS
#include "cairn/aravis/aravis_camera.hpp"
#endif
#if CAIRN_HAVE_GPIOD
#include "cairn/gpiod/libgpiod_chip.hpp"
#endif

namespace {

namespace fs = std::filesystem;
using namespace cairn;

struct Options {
  std::string config;
  std::string replay;
  bool realtime = false;
  std::string telemetry;
  std::string mavlink;
  bool dead_reckoning = false;
  std::string map_out;
  std::string trajectory;
  double max_duration_s = 0.0;
  std::string faults;
};

constexpr const char* kUsage =
    "usage: cairn-fsw --config FILE [--replay DIR] [--realtime] [--telemetry ADDR:PORT] [--mavlink ADDR:PORT]\n"
    "                 [--dead-reckoning] [--map-out FILE] [--trajectory FILE] [--max-duration SECONDS]\n"
    "                 [--faults FILE]\n"
    "  --config          the rover configuration (config/rover.yaml; keys: docs/configuration.md)\n"
    "  --replay          run on a recording (docs/recording-format.md) instead of the real drivers\n"
    "  --realtime        replay at wall-clock speed (default: as fast as possible, deterministic), and apply\n"
    "                    the configuration's realtime section (mlockall, SCHED_FIFO, CPU pinning)\n"
    "  --telemetry       send telemetry to ADDR:PORT instead of the configured destination\n"
    "  --mavlink         send MAVLink 2 HEARTBEAT and ODOMETRY to ADDR:PORT (turns the output on; overrides\n"
    "                    telemetry.mavlink.destination; docs/mavlink.md)\n"
    "  --dead-reckoning  odometry only: no vision updates (the baseline of the demo)\n"
    "  --map-out         write the final map as CSV at exit (id,type,x,y,z; rigid bodies with their points)\n"
    "  --trajectory      write the pose after every fused camera frame as TUM at exit (with --replay; the\n"
    "                    same file cairn-slam --out writes for the same recording and configuration)\n"
    "  --max-duration    stop after this many seconds of the run's timeline\n"
    "  --faults          inject the faults of this plan between the drivers and the flight software (tests;\n"
    "                    docs/configuration.md, \"Fault injection\")\n";

int usage_error(const std::string& message) {
  std::fprintf(stderr, "cairn-fsw: %s\n%s", message.c_str(), kUsage);
  return 2;
}

std::optional<Options> parse(int argc, char** argv, int& exit_code) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    if (arg == "--help" || arg == "-h") {
      std::fputs(kUsage, stdout);
      exit_code = 0;
      return std::nullopt;
    }
    if (arg == "--realtime") {
      o.realtime = true;
    } else if (arg == "--dead-reckoning") {
      o.dead_reckoning = true;
    } else if (arg == "--config" || arg == "--replay" || arg == "--telemetry" || arg == "--mavlink" ||
               arg == "--map-out" || arg == "--trajectory" || arg == "--max-duration" || arg == "--faults") {
      const char* v = value();
      if (v == nullptr) {
        exit_code = usage_error(arg + " needs a value");
        return std::nullopt;
      }
      if (arg == "--config") o.config = v;
      if (arg == "--replay") o.replay = v;
      if (arg == "--telemetry") o.telemetry = v;
      if (arg == "--mavlink") o.mavlink = v;
      if (arg == "--map-out") o.map_out = v;
      if (arg == "--trajectory") o.trajectory = v;
      if (arg == "--faults") o.faults = v;
      if (arg == "--max-duration") {
        char* end = nullptr;
        o.max_duration_s = std::strtod(v, &end);
        if (end == v || *end != '\0' || !(o.max_duration_s > 0.0) || !std::isfinite(o.max_duration_s)) {
          exit_code = usage_error("--max-duration expects a positive number of seconds, got '" + std::string(v) + "'");
          return std::nullopt;
        }
      }
    } else {
      exit_code = usage_error("unknown argument '" + arg + "'");
      return std::nullopt;
    }
  }
  if (o.config.empty()) {
    exit_code = usage_error("--config FILE is required");
    return std::nullopt;
  }
  return o;
}

// A recording without can.log: a bus that never delivers a frame.
class SilentCanBus final : public hal::CanBus {
 public:
  Status receive(std::span<hal::CanFrame>, std::size_t& count) noexcept override {
    count = 0;
    return Status::kOk;
  }
  Status send(const hal::CanFrame&) noexcept override { return Status::kOk; }
  Status set_filters(std::span<const hal::CanFilter>) noexcept override { return Status::kOk; }
  hal::CanBusState state() const noexcept override { return hal::CanBusState::kErrorActive; }
  hal::CanBusCounters counters() const noexcept override { return {}; }
};

// In replay there is no watchdog line: the heartbeat toggles this one, so its count still shows in health.
class ReplayHeartbeat final : public hal::Gpio {
 public:
  Status set_output(std::uint32_t, bool) noexcept override {
    ++counters_.writes;
    return Status::kOk;
  }
  Status read_edges(std::span<hal::GpioEdge>, std::size_t& count) noexcept override {
    count = 0;
    return Status::kOk;
  }
  hal::GpioCounters counters() const noexcept override { return counters_; }

 private:
  hal::GpioCounters counters_{};
};

// Everything the run owns, so that it outlives the flight software and is torn down after it.
struct Rig {
  std::unique_ptr<hal::Clock> clock;
  std::unique_ptr<hal::CanBus> can;
  std::unique_ptr<hal::Camera> camera;
  std::unique_ptr<udp::UdpLink> link;
  std::unique_ptr<udp::UdpLink> mavlink;  // null: MAVLink off
  std::unique_ptr<hal::Gpio> heartbeat;
#if CAIRN_HAVE_GPIOD
  std::unique_ptr<gpiod::LibgpiodChip> chip;
#endif
  replay::ReplayCanBus* replay_can = nullptr;
  std::string can_log;  // the replayed can.log's path, for the exit report
  replay::ReplayCamera* replay_camera = nullptr;
  Timestamp replay_start{};
};

std::unique_ptr<app::FlightSoftware> g_flight;

extern "C" void on_signal(int) { g_flight->request_stop(); }

bool build_replay(const Options& o, const app::FswConfig& c, Rig& rig) {
  std::error_code ec;
  if (!fs::is_directory(o.replay, ec)) {
    std::fprintf(stderr, "cairn-fsw: --replay %s: no such recording directory\n", o.replay.c_str());
    return false;
  }
  const fs::path dir(o.replay);
  const bool has_can = fs::is_regular_file(dir / replay::kCanLog, ec);
  const bool has_camera = fs::is_regular_file(dir / replay::kCameraDir / replay::kFramesCsv, ec);
  if (!has_can && !has_camera) {
    std::fprintf(stderr, "cairn-fsw: --replay %s: not a recording: neither %s nor %s/%s is there "
                 "(docs/recording-format.md)\n", o.replay.c_str(), replay::kCanLog, replay::kCameraDir, replay::kFramesCsv);
    return false;
  }
  const Result<Timestamp> start = replay::recording_start(o.replay);
  if (!start.ok()) {
    std::fprintf(stderr, "cairn-fsw: --replay %s: the recording holds no frame (%s)\n", o.replay.c_str(),
                 to_string(start.status()));
    return false;
  }
  rig.replay_start = start.value();
  rig.clock = std::make_unique<replay::ReplayClock>(
      o.realtime ? replay::ReplayClockMode::kRealTime : replay::ReplayClockMode::kFast, start.value());
  if (has_can) {
    auto bus = std::make_unique<replay::ReplayCanBus>(*rig.clock);
    replay::ReplayCanConfig rc;
    rc.log_path = (dir / replay::kCanLog).string();  // every interface of the log: recordings name theirs freely
    if (const Status s = bus->open(rc); !ok(s)) {
      std::fprintf(stderr, "cairn-fsw: %s: cannot open (%s)\n", rc.log_path.c_str(), to_string(s));
      return false;
    }
    rig.replay_can = bus.get();
    rig.can_log = rc.log_path;
    rig.can = std::move(bus);
  } else {
    rig.can = std::make_unique<SilentCanBus>();
  }
  if (has_camera) {
    auto camera = std::make_unique<replay::ReplayCamera>(*rig.clock);
    replay::ReplayCameraConfig cc;
    cc.directory = (dir / replay::kCameraDir).string();
    cc.pool_size = c.camera.pool_slots;
    cc.max_width = c.camera.width;
    cc.max_height = c.camera.height;
    // At wall speed the files are read ahead by the driver's reader thread, not in the camera task: a real
    // camera's frames arrive by DMA, and a file read that misses the page cache blocks for milliseconds. The fast
    // mode reads in the task (deterministic).
    cc.prefetch = o.realtime;
    if (const Status s = camera->open(cc); !ok(s)) {
      if (s == Status::kInvalidInput) {
        std::fprintf(stderr, "cairn-fsw: %s/%s:%llu: malformed or out-of-order line\n", cc.directory.c_str(),
                     replay::kFramesCsv, static_cast<unsigned long long>(camera->bad_line()));
      } else {
        std::fprintf(stderr, "cairn-fsw: %s: cannot open the camera recording (%s)\n", cc.directory.c_str(),
                     to_string(s));
      }
      return false;
    }
    rig.replay_camera = camera.get();
    rig.camera = std::move(camera);
  }
  if (c.heartbeat.enabled) rig.heartbeat = std::make_unique<ReplayHeartbeat>();
  return true;
}

bool build_real(const app::FswConfig& c, Rig& rig) {
  rig.clock = std::make_unique<clock::MonotonicClock>();
  socketcan::SocketCanConfig sc;
  sc.interface = c.can.interface;
  auto bus = std::make_unique<socketcan::SocketCanBus>(sc, socketcan::posix_sys_calls());
  if (const Status s = bus->open(); !ok(s)) {
    if (s == Status::kNotFound) {
      // The interface may come up later; the driver keeps reopening it with backoff.
      std::fprintf(stderr, "cairn-fsw: warning: CAN interface %s not found (%s); retrying while running\n",
                   c.can.interface.c_str(), std::strerror(bus->last_errno()));
    } else {
      std::fprintf(stderr, "cairn-fsw: CAN interface %s: %s (%s)\n", c.can.interface.c_str(), to_string(s),
                   std::strerror(bus->last_errno()));
      return false;
    }
  }
  rig.can = std::move(bus);
  switch (c.camera.driver) {
    case app::CameraDriver::kV4l2: {
      v4l2::V4l2Config vc;
      vc.device = c.camera.device;
      vc.width = c.camera.width;
      vc.height = c.camera.height;
      vc.format = c.camera.pixel_format;
      vc.pool_slots = c.camera.pool_slots;
      rig.camera = std::make_unique<v4l2::V4l2Camera>(vc, v4l2::linux_syscalls(), *rig.clock);
      break;
    }
    case app::CameraDriver::kAravis: {
#if CAIRN_HAVE_ARAVIS
      aravis::AravisConfig ac;
      ac.device_id = c.camera.device;
      ac.width = c.camera.width;
      ac.height = c.camera.height;
      ac.frame_rate_hz = c.camera.rate_hz;
      ac.format = c.camera.pixel_format;
      ac.pool_slots = c.camera.pool_slots;
      rig.camera = std::make_unique<aravis::AravisCamera>(ac, *rig.clock);
      break;
#else
      std::fprintf(stderr, "cairn-fsw: %s: camera.driver aravis: this build has no Aravis driver (libaravis-0.8 "
                   "was not found when it was configured)\n", c.file.c_str());
      return false;
#endif
    }
    case app::CameraDriver::kReplay:
      std::fprintf(stderr, "cairn-fsw: %s: camera.driver replay needs --replay DIR\n", c.file.c_str());
      return false;
  }
  if (c.heartbeat.enabled) {
#if CAIRN_HAVE_GPIOD
    rig.chip = std::make_unique<gpiod::LibgpiodChip>();
    gpiod::GpiodConfig gc;
    gc.chip = c.heartbeat.chip;
    gc.consumer = "cairn-fsw heartbeat";
    gc.outputs.push_back({c.heartbeat.line, false});
    auto gpio = std::make_unique<gpiod::GpiodGpio>(gc, *rig.chip);
    if (const Status s = gpio->init(); !ok(s)) {
      std::fprintf(stderr, "cairn-fsw: heartbeat GPIO %s line %u: %s\n", c.heartbeat.chip.c_str(), c.heartbeat.line,
                   to_string(s));
      return false;
    }
    rig.heartbeat = std::move(gpio);
#else
    std::fprintf(stderr, "cairn-fsw: %s: heartbeat.enabled: this build has no libgpiod driver\n", c.file.c_str());
    return false;
#endif
  }
  return true;
}

// The decorators of --faults (tests) between the drivers and the flight software, owned beside the Rig.
struct FaultRig {
  std::unique_ptr<fault::FaultCanBus> can;
  std::unique_ptr<fault::FaultCamera> camera;
  std::unique_ptr<fault::FaultClock> clock;
  std::unique_ptr<fault::FaultLink> link;

  // Loads the plan of --faults and puts a decorator in front of every driver it names; false: the plan cannot be
  // used (the reason is printed).
  bool wire_faults(const Options& o, const app::FswConfig& c, Rig& rig, bool replay, app::FlightHal& hal,
                   app::FlightOptions& fo) {
    app::FaultConfig plan;
    std::string error;
    if (!app::load_fault_config(o.faults, plan, error)) {
      std::fprintf(stderr, "cairn-fsw: %s\n", error.c_str());
      return false;
    }
    const Timestamp origin = replay ? rig.replay_start : rig.clock->now();
    std::string what;
    if (plan.can_enabled) {
      can = std::make_unique<fault::FaultCanBus>(*rig.can, plan.can);
      can->set_origin(origin);
      hal.can = can.get();
      what += " can";
    }
    if (plan.camera_enabled && rig.camera) {
      camera = std::make_unique<fault::FaultCamera>(*rig.camera, plan.camera);
      if (const Status s = camera->init(c.camera.pool_slots, c.camera.width, c.camera.height); !ok(s)) {
        std::fprintf(stderr, "cairn-fsw: --faults: camera fault pool: %s\n", to_string(s));
        return false;
      }
      camera->set_origin(origin);
      hal.camera = camera.get();
      what += " camera";
    }
    if (plan.clock_enabled) {
      clock = std::make_unique<fault::FaultClock>(*rig.clock, plan.clock_jumps);
      clock->set_origin(origin);
      hal.clock = clock.get();
      what += " clock";
    }
    if (plan.link_enabled) {
      link = std::make_unique<fault::FaultLink>(*rig.link, *rig.clock, plan.link_down);
      hal.link = link.get();
      what += " link";
    }
    if (plan.decoded_enabled) {
      fo.inject_decoded_faults = true;
      fo.decoded_faults = plan.decoded;
      what += " decoded";
    }
    std::fprintf(stderr, "cairn-fsw: warning: injecting faults from %s into:%s\n", o.faults.c_str(),
                 what.empty() ? " nothing" : what.c_str());
    return true;
  }
};

// A run that dropped inputs says so in words, once per kind, with where the first one was (the replay drivers
// know the file and line; the real ones only count).
void warn_about_drops(const app::FlightSoftware& flight, const Rig& rig) {
  const app::InputDrops d = flight.input_drops();
  if (d.camera_bad_frames > 0) {
    std::string first;
    if (rig.replay_camera != nullptr && rig.replay_camera->first_bad_frame() != replay::ReplayCamera::kNoFrame) {
      const std::size_t i = rig.replay_camera->first_bad_frame();
      first = " (the first: frame " + std::to_string(i) + ", " + rig.replay_camera->frame_file(i) + ")";
    }
    std::fprintf(stderr, "cairn-fsw: warning: %llu camera frames could not be read or used and were left out%s\n",
                 static_cast<unsigned long long>(d.camera_bad_frames), first.c_str());
  }
  if (d.camera_time_errors > 0) {
    std::fprintf(stderr, "cairn-fsw: warning: %llu camera frames had no time or one not after the previous frame's\n",
                 static_cast<unsigned long long>(d.camera_time_errors));
  }
  if (d.camera_drops > 0 || d.camera_pool_exhausted > 0) {
    std::fprintf(stderr, "cairn-fsw: warning: %llu camera frames were dropped (%llu due while every buffer was held)\n",
                 static_cast<unsigned long long>(d.camera_drops), static_cast<unsigned long long>(d.camera_pool_exhausted));
  }
  if (d.can_malformed > 0) {
    std::string first;
    if (rig.replay_can != nullptr && rig.replay_can->malformed_lines().count > 0) {
      first = " (the first: " + rig.can_log + ":" + std::to_string(rig.replay_can->malformed_lines().reported()[0]) + ")";
    }
    std::fprintf(stderr, "cairn-fsw: warning: %llu CAN frames were malformed and left out%s\n",
                 static_cast<unsigned long long>(d.can_malformed), first.c_str());
  }
  if (d.can_wrong_length + d.can_refused > 0) {
    std::fprintf(stderr, "cairn-fsw: warning: %llu CAN frames had a wrong length and %llu were refused (checksum, "
                 "rolling counter, implausible value, full buffer)\n",
                 static_cast<unsigned long long>(d.can_wrong_length), static_cast<unsigned long long>(d.can_refused));
  }
  if (d.can_time_jumps > 0) {
    std::fprintf(stderr, "cairn-fsw: warning: %llu CAN samples had times out of place (a jump, late or duplicate)\n",
                 static_cast<unsigned long long>(d.can_time_jumps));
  }
}

// Steps the executive until the recording is exhausted and drained, --max-duration passes or a stop is requested;
// the status is the last step's.
Status run_flight(const Options& o, const Rig& rig, bool replay, app::FlightSummary& summary) {
  // ---- run: from here on nothing of ours may touch the heap ----
  app::heap_counter_arm();
  const Timestamp start = g_flight->start_time();
  const Duration max_duration = Duration::from_seconds(o.max_duration_s);
  const std::uint64_t kMaxDrainFrames = 10'000;  // bounds the drain should the estimator never catch up
  std::uint64_t drain_frames = 0;
  Status run_status = Status::kOk;
  for (;;) {
    run_status = g_flight->step();
    if (!ok(run_status) || g_flight->stop_requested()) break;
    if (max_duration.ns > 0 && rig.clock->now() - start >= max_duration) break;
    if (replay) {
      const bool exhausted = (rig.replay_can == nullptr || rig.replay_can->finished()) &&
                             (rig.replay_camera == nullptr || rig.replay_camera->finished());
      if (exhausted && drain_frames == 0) g_flight->end_of_input();
      if (exhausted && (++drain_frames > kMaxDrainFrames || g_flight->drained())) break;
    }
  }
  g_flight->send_final_telemetry();
  summary = g_flight->summary();
  app::heap_counter_disarm();
  // ---- end of run ----
  return run_status;
}

// The exit report on stderr: the run's counts, the tasks' timing, and the estimator's and integrity monitor's
// counts as key=value pairs.
void report_run(const app::FlightSoftware& flight, const app::FlightSummary& s) {
  // The groups' threads have ended (send_final_telemetry): every group's record may be read here. The tasks in
  // the health packet's order, the frame figures the largest of any group.
  const exec::ExecutiveHealth& eh = flight.executive().health();
  Duration max_task{};
  Duration frame_max = eh.frame_max;
  Duration wake_max = eh.wake_latency_max;
  std::array<const exec::TaskHealth*, exec::kMaxTasks> ordered{};
  std::size_t task_count = 0;
  for (std::size_t g = 0; g < flight.group_count(); ++g) {
    const exec::ExecutiveHealth& gh = flight.group_executive(g).health();
    if (gh.frame_max > frame_max) frame_max = gh.frame_max;
    if (gh.wake_latency_max > wake_max) wake_max = gh.wake_latency_max;
    for (std::size_t j = 0; j < gh.task_count; ++j) {
      const std::size_t id = flight.packet_task_id(g, j);
      if (id < ordered.size()) ordered[id] = &gh.tasks[j];
      ++task_count;
    }
  }
  std::string tasks;
  for (std::size_t i = 0; i < task_count && i < ordered.size(); ++i) {
    if (ordered[i] == nullptr) continue;
    const exec::TaskHealth& t = *ordered[i];
    if (t.max > max_task) max_task = t.max;
    char item[224];
    std::snprintf(item, sizeof item, "%s%s max %.3f mean %.3f ms (budget %.3f, %llu overruns)", i == 0 ? "" : ", ",
                  t.name.data(), t.max.seconds_f() * 1e3, t.mean().seconds_f() * 1e3, t.budget.seconds_f() * 1e3,
                  static_cast<unsigned long long>(t.overruns));
    tasks += item;
    // On a wall clock, the task's own CPU time beside it: an overrun within the CPU budget was time off the CPU.
    if (t.cpu_runs > 0) {
      std::snprintf(item, sizeof item, " [cpu max %.3f mean %.3f ms, %llu overruns off-CPU]", t.cpu_max.seconds_f() * 1e3,
                    t.cpu_mean().seconds_f() * 1e3, static_cast<unsigned long long>(t.off_cpu_overruns));
      tasks += item;
    }
  }
  std::fprintf(stderr,
               "cairn-fsw: done: %llu camera frames (%llu estimated, %llu dropped), %llu CAN frames, %llu poses sent "
               "(%llu packets, %llu send failures), %llu overruns, %llu slips, max task %.3f ms, %llu heap "
               "allocations after init\n",
               static_cast<unsigned long long>(s.camera_frames), static_cast<unsigned long long>(s.frames_processed),
               static_cast<unsigned long long>(s.frames_dropped), static_cast<unsigned long long>(s.can_frames),
               static_cast<unsigned long long>(s.poses_sent), static_cast<unsigned long long>(s.packets_sent),
               static_cast<unsigned long long>(s.send_failures), static_cast<unsigned long long>(s.overruns),
               static_cast<unsigned long long>(s.slips), max_task.seconds_f() * 1e3,
               static_cast<unsigned long long>(s.heap_allocations));
  std::fprintf(stderr, "cairn-fsw: tasks: %s; frame max %.3f ms, wake latency max %.3f ms\n", tasks.c_str(),
               frame_max.seconds_f() * 1e3, wake_max.seconds_f() * 1e3);
  std::fprintf(stderr, "cairn-fsw: link: send max %.3f ms, %llu sends over %.3f ms\n", s.send_max.seconds_f() * 1e3,
               static_cast<unsigned long long>(s.slow_sends), app::kSlowSend.seconds_f() * 1e3);
  std::fprintf(stderr, "cairn-fsw: mavlink: heartbeats=%llu odometry=%llu send_failures=%llu reset_counter=%llu\n",
               static_cast<unsigned long long>(s.mavlink.heartbeats), static_cast<unsigned long long>(s.mavlink.odometry),
               static_cast<unsigned long long>(s.mavlink.send_failures),
               static_cast<unsigned long long>(flight.estimate_resets() & 0xFFu));
  // The estimator's own counts, as key=value pairs for scripts (the demo's report reads them).
  const estimation::EstimatorHealth& est = flight.slam().estimator().health();
  const slam::RoverSlamHealth& sh = flight.slam().health();
  std::fprintf(stderr,
               "cairn-fsw: estimator: landmarks_created=%llu rigid_bodies_created=%llu id_to_xyz=%llu deleted=%llu "
               "associations=%llu accepted_blocks=%llu gated_blocks=%llu nis_mean=%.3f faults=%llu lost_events=%llu "
               "recoveries=%llu frames_lost=%llu relocalisations=%llu relocalisations_confirmed=%llu "
               "covariance_slices=%llu covariance_repairs=%llu mirrored_removed=%llu\n",
               static_cast<unsigned long long>(sh.landmarks_created),
               static_cast<unsigned long long>(est.rigid_bodies_created), static_cast<unsigned long long>(est.id_to_xyz),
               static_cast<unsigned long long>(est.deleted), static_cast<unsigned long long>(sh.associations),
               static_cast<unsigned long long>(est.accepted), static_cast<unsigned long long>(est.gated), est.nis_mean,
               static_cast<unsigned long long>(est.faults), static_cast<unsigned long long>(sh.lost_events),
               static_cast<unsigned long long>(sh.recoveries), static_cast<unsigned long long>(sh.frames_lost),
               static_cast<unsigned long long>(sh.relocalisations),
               static_cast<unsigned long long>(sh.relocalisations_confirmed),
               static_cast<unsigned long long>(est.covariance_slices_checked),
               static_cast<unsigned long long>(est.covariance_repairs),
               static_cast<unsigned long long>(est.mirrored_removed));
  const app::InputDrops d = flight.input_drops();
  std::fprintf(stderr,
               "cairn-fsw: inputs: camera_drops=%llu camera_bad_frames=%llu can_rejected=%llu rejected_inputs=%llu "
               "(camera_time_errors=%llu camera_pool_exhausted=%llu can_malformed=%llu can_wrong_length=%llu "
               "can_refused=%llu can_time_jumps=%llu can_unknown_id=%llu)\n",
               static_cast<unsigned long long>(d.camera_drops), static_cast<unsigned long long>(d.camera_bad_frames),
               static_cast<unsigned long long>(d.can_rejected()), static_cast<unsigned long long>(d.rejected_inputs),
               static_cast<unsigned long long>(d.camera_time_errors),
               static_cast<unsigned long long>(d.camera_pool_exhausted), static_cast<unsigned long long>(d.can_malformed),
               static_cast<unsigned long long>(d.can_wrong_length), static_cast<unsigned long long>(d.can_refused),
               static_cast<unsigned long long>(d.can_time_jumps), static_cast<unsigned long long>(d.can_unknown_id));
  const integrity::IntegrityCounters& ic = flight.integrity().counters();
  const integrity::InputGateCounters& gc = flight.input_gate().counters();
  std::fprintf(stderr,
               "cairn-fsw: integrity: divergences=%llu resets=%llu nis=%llu psd=%llu not_finite=%llu position=%llu "
               "speed=%llu quaternion=%llu estimator_fault=%llu frames_suspended=%llu inputs_refused=%llu "
               "(gyro_non_finite=%llu gyro_out_of_range=%llu wheel_out_of_range=%llu wheel_rebased=%llu "
               "time_ahead=%llu time_behind=%llu) decoded_faults_injected=%llu silent_steps=%llu held_steps=%llu\n",
               static_cast<unsigned long long>(ic.divergences), static_cast<unsigned long long>(ic.resets),
               static_cast<unsigned long long>(ic.by_reason[1]), static_cast<unsigned long long>(ic.by_reason[2]),
               static_cast<unsigned long long>(ic.by_reason[3]), static_cast<unsigned long long>(ic.by_reason[4]),
               static_cast<unsigned long long>(ic.by_reason[5]), static_cast<unsigned long long>(ic.by_reason[6]),
               static_cast<unsigned long long>(ic.by_reason[7]), static_cast<unsigned long long>(s.frames_suspended),
               static_cast<unsigned long long>(gc.rejected()), static_cast<unsigned long long>(gc.gyro_non_finite),
               static_cast<unsigned long long>(gc.gyro_out_of_range),
               static_cast<unsigned long long>(gc.wheel_out_of_range), static_cast<unsigned long long>(gc.wheel_rebased),
               static_cast<unsigned long long>(gc.time_ahead), static_cast<unsigned long long>(gc.time_behind),
               static_cast<unsigned long long>(flight.decoded_faults().counters().total()),
               static_cast<unsigned long long>(flight.slam().motion_model().counters().dead),
               static_cast<unsigned long long>(flight.slam().motion_model().counters().hold));
}

}  // namespace

int main(int argc, char** argv) {
  int exit_code = 0;
  const std::optional<Options> options = parse(argc, argv, exit_code);
  if (!options) return exit_code;

  app::FswConfig config;
  std::string error;
  if (!app::load_fsw_config(options->config, config, error)) {
    std::fprintf(stderr, "cairn-fsw: %s\n", error.c_str());
    return 1;
  }
  if (!options->replay.empty()) {
    // Calibration belongs to the recording: its camera's lens and mounting replace the configuration's.
    const std::string recording_yaml = (fs::path(options->replay) / "recording.yaml").string();
    std::error_code ec;
    bool applied = false;
    if (fs::is_regular_file(recording_yaml, ec) && !app::apply_recording_calibration(recording_yaml, config, applied, error)) {
      std::fprintf(stderr, "cairn-fsw: %s\n", error.c_str());
      return 1;
    }
    if (applied) std::fprintf(stderr, "cairn-fsw: camera calibration from %s\n", recording_yaml.c_str());
  }
  if (!options->telemetry.empty()) config.telemetry.destination = options->telemetry;
  std::uint32_t address = 0;
  std::uint16_t port = 0;
  if (!ok(udp::parse_endpoint(config.telemetry.destination, address, port)) || port == 0) {
    std::fprintf(stderr, "cairn-fsw: telemetry destination '%s': expected IPv4 ADDR:PORT with a port in 1..65535\n",
                 config.telemetry.destination.c_str());
    return options->telemetry.empty() ? 1 : 2;
  }
  app::MavlinkSettings& mavlink = config.telemetry.mavlink;
  if (!options->mavlink.empty()) {
    mavlink.enabled = true;
    mavlink.destination = options->mavlink;
  }
  if (mavlink.enabled && (!ok(udp::parse_endpoint(mavlink.destination, address, port)) || port == 0)) {
    std::fprintf(stderr, "cairn-fsw: MAVLink destination '%s': expected IPv4 ADDR:PORT with a port in 1..65535\n",
                 mavlink.destination.c_str());
    return options->mavlink.empty() ? 1 : 2;
  }

  Rig rig;
  const bool replay = !options->replay.empty();
  if (!(replay ? build_replay(*options, config, rig) : build_real(config, rig))) return 1;

  rig.link = std::make_unique<udp::UdpLink>();
  udp::UdpConfig uc;
  uc.destination = config.telemetry.destination;
  if (const Status s = rig.link->open(uc); !ok(s)) {
    std::fprintf(stderr, "cairn-fsw: telemetry destination %s: cannot open a UDP socket (%s: %s)\n",
                 uc.destination.c_str(), to_string(s), std::strerror(rig.link->last_errno()));
    return 1;
  }

  // MAVLink: a socket and destination of its own, through the same UDP driver as the CCSDS telemetry.
  if (mavlink.enabled) {
    rig.mavlink = std::make_unique<udp::UdpLink>();
    udp::UdpConfig mc;
    mc.destination = mavlink.destination;
    if (const Status s = rig.mavlink->open(mc); !ok(s)) {
      std::fprintf(stderr, "cairn-fsw: MAVLink destination %s: cannot open a UDP socket (%s: %s)\n",
                   mc.destination.c_str(), to_string(s), std::strerror(rig.mavlink->last_errno()));
      return 1;
    }
  }

  app::FlightOptions fo;
  fo.dead_reckoning = options->dead_reckoning;
  if (!options->trajectory.empty()) {
    if (rig.replay_camera == nullptr) {
      std::fprintf(stderr, "cairn-fsw: --trajectory needs --replay with a camera recording\n");
      return 2;
    }
    fo.trajectory_capacity = rig.replay_camera->frame_count();
  }
  fo.heap_allocations = &app::heap_counter_allocations;
  // Real-time setup where time is real: the real drivers, or a replay at wall speed. There the rate groups may
  // have threads of their own (group_plan.hpp); the main thread runs the main group on its core.
  const bool wall_time = !replay || options->realtime;
  fo.groups = app::plan_groups(config, wall_time);
  if (!fo.groups.note.empty()) std::fprintf(stderr, "cairn-fsw: warning: %s\n", fo.groups.note.c_str());
  if (wall_time) {
    exec::RealtimeConfig main_thread = config.realtime;
    main_thread.cpu = fo.groups.main_cpu;
    const exec::RealtimeReport report = exec::apply_realtime(main_thread);
    for (const exec::RealtimeStepResult& step : report.steps) {
      if (step.attempted && !ok(step.status)) std::fprintf(stderr, "cairn-fsw: warning: %s\n", step.message.data());
    }
    fo.realtime_degraded = !report.all_ok();
    fo.realtime = report;
  }

  app::FlightHal hal;
  hal.clock = rig.clock.get();
  hal.can = rig.can.get();
  hal.camera = rig.camera.get();
  hal.link = rig.link.get();
  hal.mavlink = rig.mavlink.get();
  hal.heartbeat = rig.heartbeat.get();
  // Fault injection: decorators between the drivers and the flight software, timed from the run's start.
  FaultRig faults;
  if (!options->faults.empty() && !faults.wire_faults(*options, config, rig, replay, hal, fo)) return 1;
  g_flight = std::make_unique<app::FlightSoftware>();
  if (const Status s = g_flight->init(config, hal, fo, error); !ok(s)) {
    std::fprintf(stderr, "cairn-fsw: %s\n", error.c_str());
    return 1;
  }
  // A wall-speed replay starts its timeline now, not when the clock was built before the init work.
  if (replay && options->realtime) static_cast<replay::ReplayClock*>(rig.clock.get())->restart(rig.replay_start);
  if (const Status s = g_flight->start(error); !ok(s)) {
    std::fprintf(stderr, "cairn-fsw: %s\n", error.c_str());
    return 1;
  }
  struct sigaction act{};
  act.sa_handler = on_signal;
  sigemptyset(&act.sa_mask);
  sigaction(SIGINT, &act, nullptr);
  sigaction(SIGTERM, &act, nullptr);
  std::fprintf(stderr, "cairn-fsw: running (%s%s), telemetry to %s%s%s\n",
               replay ? (options->realtime ? "replay at wall speed" : "fast replay") : "real drivers",
               options->dead_reckoning ? ", dead reckoning" : "", config.telemetry.destination.c_str(),
               mavlink.enabled ? ", MAVLink to " : "", mavlink.enabled ? mavlink.destination.c_str() : "");
  if (!app::heap_counter_active()) std::fprintf(stderr, "cairn-fsw: warning: the heap counter is not active\n");

  if (g_flight->group_mode() == exec::GroupMode::kThreads) {
    for (std::size_t g = 0; g < g_flight->group_count(); ++g) {
      if (g == config.main_group) continue;
      std::fprintf(stderr, "cairn-fsw: rate group '%s' on its own thread, CPU %d\n", config.groups[g].name.c_str(),
                   fo.groups.cpu[g]);
      for (const exec::RealtimeStepResult& step : g_flight->thread_report(g).steps) {
        if (step.attempted && !ok(step.status)) {
          std::fprintf(stderr, "cairn-fsw: warning: group '%s': %s\n", config.groups[g].name.c_str(), step.message.data());
        }
      }
    }
  }

  app::FlightSummary summary;
  const Status run_status = run_flight(*options, rig, replay, summary);

  report_run(*g_flight, summary);
  warn_about_drops(*g_flight, rig);
  if (!options->map_out.empty() && !app::write_map_csv(g_flight->slam(), options->map_out)) {
    std::fprintf(stderr, "cairn-fsw: cannot write the map to '%s': %s\n", options->map_out.c_str(), std::strerror(errno));
    return 1;
  }
  if (!options->trajectory.empty() && !g_flight->trajectory().write_tum(options->trajectory)) {
    std::fprintf(stderr, "cairn-fsw: cannot write the trajectory to '%s': %s\n", options->trajectory.c_str(),
                 std::strerror(errno));
    return 1;
  }
  if (!ok(run_status)) {
    std::fprintf(stderr, "cairn-fsw: the run ended on a clock failure (%s)\n", to_string(run_status));
    return 3;
  }
  return 0;
}
