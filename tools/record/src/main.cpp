// cairn-record --out DIR [--can IFACE] [--camera v4l2:DEVICE|aravis:ID] [--size WxH] [--rate HZ]
//              [--intrinsics FX,FY,CX,CY] [--duration S]
// Records CAN traffic and camera frames from the real drivers into the recording format
// (docs/recording-format.md), until SIGINT/SIGTERM or --duration. Progress goes to stderr once a second.
#include <csignal>
#include <filesystem>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "cairn/clock/monotonic_clock.hpp"
#include "cairn/record/recorder.hpp"
#include "cairn/socketcan/socketcan_bus.hpp"
#include "cairn/v4l2/v4l2_camera.hpp"
#ifdef CAIRN_RECORD_HAVE_ARAVIS
#include "cairn/aravis/aravis_camera.hpp"
#endif

namespace {

using namespace cairn;

constexpr const char* kUsage =
    "usage: cairn-record --out DIR [--can IFACE] [--camera v4l2:DEVICE|aravis:ID] [--size WxH] [--rate HZ]\n"
    "                    [--intrinsics FX,FY,CX,CY] [--duration SECONDS]\n"
    "  --out         the recording directory to create (must not exist or be empty)\n"
    "  --can         SocketCAN interface to record into can.log (e.g. can0)\n"
    "  --camera      v4l2:/dev/videoN or aravis:ID (ID empty: the first camera found) into camera0/\n"
    "  --size        camera image size (default 640x480)\n"
    "  --rate        camera frame rate in Hz, written into recording.yaml (Aravis also sets it; default 15)\n"
    "  --intrinsics  pinhole calibration written into recording.yaml (default: unknown, zeros)\n"
    "  --duration    stop after this many seconds (default: at SIGINT or SIGTERM)\n";

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

int usage_error(const std::string& message) {
  std::fprintf(stderr, "cairn-record: %s\n%s", message.c_str(), kUsage);
  return 2;
}

bool parse_size(std::string_view s, std::int32_t& w, std::int32_t& h) {
  const auto x = s.find('x');
  if (x == std::string_view::npos) return false;
  w = std::atoi(std::string(s.substr(0, x)).c_str());
  h = std::atoi(std::string(s.substr(x + 1)).c_str());
  return w > 0 && h > 0 && w <= 16384 && h <= 16384;
}

bool parse_numbers(const std::string& s, double* out, int n) {
  const char* p = s.c_str();
  for (int i = 0; i < n; ++i) {
    char* end = nullptr;
    out[i] = std::strtod(p, &end);
    if (end == p) return false;
    p = end;
    if (i + 1 < n) {
      if (*p != ',') return false;
      ++p;
    }
  }
  return *p == '\0';
}

}  // namespace

int main(int argc, char** argv) {
  record::RecorderOptions options;
  std::string can_iface;
  std::string camera_spec;
  std::int32_t width = 640;
  std::int32_t height = 480;
  double rate = 15.0;
  double duration = 0.0;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (i + 1 >= argc) return usage_error(std::string(a) + ": needs a value");
    const std::string v = argv[++i];
    if (a == "--out") {
      options.out = v;
    } else if (a == "--can") {
      can_iface = v;
    } else if (a == "--camera") {
      camera_spec = v;
    } else if (a == "--size") {
      if (!parse_size(v, width, height)) return usage_error("--size `" + v + "`: expected WIDTHxHEIGHT");
    } else if (a == "--rate") {
      rate = std::atof(v.c_str());
      if (!(rate > 0.0 && rate < 10000.0)) return usage_error("--rate `" + v + "`: expected a positive rate in Hz");
    } else if (a == "--intrinsics") {
      if (!parse_numbers(v, options.description.camera.intrinsics.data(), 4)) {
        return usage_error("--intrinsics `" + v + "`: expected FX,FY,CX,CY");
      }
    } else if (a == "--duration") {
      duration = std::atof(v.c_str());
      if (!(duration > 0.0)) return usage_error("--duration `" + v + "`: expected positive seconds");
    } else {
      return usage_error("unknown option " + std::string(a));
    }
  }
  if (options.out.empty()) return usage_error("--out is required");
  if (can_iface.empty() && camera_spec.empty()) return usage_error("nothing to record: give --can and/or --camera");

  {  // before any device is opened: a recording is never overwritten
    std::error_code ec;
    if (std::filesystem::exists(options.out, ec) && !std::filesystem::is_empty(options.out, ec)) {
      std::fprintf(stderr, "cairn-record: %s exists and is not empty (a recording is never overwritten)\n",
                   options.out.c_str());
      return 1;
    }
  }
  clock::MonotonicClock clock;
  std::unique_ptr<socketcan::SocketCanBus> can;
  if (!can_iface.empty()) {
    socketcan::SocketCanConfig config;
    config.interface = can_iface;
    can = std::make_unique<socketcan::SocketCanBus>(config, socketcan::posix_sys_calls());
    if (const Status s = can->open(); !ok(s)) {
      std::fprintf(stderr, "cairn-record: cannot open CAN interface %s: %s%s\n", can_iface.c_str(), to_string(s),
                   s == Status::kUnsupported ? " (this kernel has no SocketCAN: AF_CAN is missing)" : "");
      return 1;
    }
    options.can_interface = can_iface;
  }
  std::unique_ptr<hal::Camera> camera;
  if (!camera_spec.empty()) {
    const auto colon = camera_spec.find(':');
    const std::string kind = camera_spec.substr(0, colon);
    const std::string id = colon == std::string::npos ? std::string{} : camera_spec.substr(colon + 1);
    if (kind == "v4l2") {
      v4l2::V4l2Config config;
      config.device = id.empty() ? "/dev/video0" : id;
      config.width = width;
      config.height = height;
      camera = std::make_unique<v4l2::V4l2Camera>(config, v4l2::linux_syscalls(), clock);
#ifdef CAIRN_RECORD_HAVE_ARAVIS
    } else if (kind == "aravis") {
      aravis::AravisConfig config;
      config.device_id = id;
      config.width = width;
      config.height = height;
      config.frame_rate_hz = rate;
      camera = std::make_unique<aravis::AravisCamera>(config, clock);
#endif
    } else {
      return usage_error("--camera `" + camera_spec + "`: expected v4l2:DEVICE or aravis:ID (aravis only when built with Aravis)");
    }
    // kDeviceLost: not there yet (a camera still booting); the drivers retry from acquire_latest().
    if (const Status s = camera->start(); !ok(s) && s != Status::kDeviceLost) {
      std::fprintf(stderr, "cairn-record: cannot start camera %s: %s\n", camera_spec.c_str(), to_string(s));
      return 1;
    }
  }
  options.description.dataset = "rover";
  options.description.source = camera_spec.empty() ? can_iface : camera_spec;
  options.description.body_frame = "rover body: x forward, y left, z up";
  options.description.world_frame = "none (no ground truth recorded)";
  options.description.groundtruth_of.clear();
  options.description.camera.width = width;
  options.description.camera.height = height;
  options.description.camera.rate_hz = rate;

  record::Recorder recorder;
  if (const Status s = recorder.open(options, can.get(), camera.get()); !ok(s)) {
    std::fprintf(stderr, "cairn-record: %s\n", recorder.last_error().c_str());
    return 1;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const Timestamp start = clock.now();
  Timestamp next_progress = start + Duration::seconds(1);
  while (g_stop == 0) {
    (void)recorder.poll();
    const Timestamp now = clock.now();
    if (duration > 0.0 && (now - start).seconds_f() >= duration) break;
    if (now >= next_progress) {
      const auto& c = recorder.counters();
      std::fprintf(stderr, "\rcairn-record: %.0f s, %llu CAN frames, %llu camera frames, %llu write errors   ",
                   (now - start).seconds_f(), static_cast<unsigned long long>(c.can_frames),
                   static_cast<unsigned long long>(c.camera_frames), static_cast<unsigned long long>(c.write_errors));
      next_progress = next_progress + Duration::seconds(1);
    }
    (void)clock.sleep_until(now + Duration::milliseconds(1));
  }
  if (camera) (void)camera->stop();
  const Status closed = recorder.close();
  const auto& c = recorder.counters();
  std::fprintf(stderr, "\ncairn-record: %s: %llu CAN frames, %llu camera frames, %llu camera errors, %llu write errors\n",
               options.out.c_str(), static_cast<unsigned long long>(c.can_frames),
               static_cast<unsigned long long>(c.camera_frames), static_cast<unsigned long long>(c.camera_errors),
               static_cast<unsigned long long>(c.write_errors));
  return ok(closed) ? 0 : 1;
}
