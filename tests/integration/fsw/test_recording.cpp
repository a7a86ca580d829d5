#include "test_recording.hpp"

#include <cmath>
#include <cstdint>
#include <fstream>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

#include "cairn/candump/candump.hpp"
#include "cairn/odometry/dbc.hpp"
#include "cairn/odometry/frame_validator.hpp"
#include "cairn/replay/pgm.hpp"

namespace cairn::test {
namespace {

namespace fs = std::filesystem;
using odometry::DbcTables;
using odometry::MessageDef;
using odometry::SignalValue;

struct Encoder {
  std::unique_ptr<DbcTables> tables = std::make_unique<DbcTables>();
  odometry::FrameValidator sealer;
  std::uint8_t wheel_counter = 0;
  std::uint8_t gyro_counter = 0;

  std::string init() {
    odometry::DbcParseError err;
    const std::string dbc = std::string(CAIRN_SOURCE_DIR) + "/config/rover.dbc";
    if (!ok(odometry::load_dbc(dbc.c_str(), *tables, err))) return dbc + ": " + err.message.data();
    if (!ok(sealer.init(*tables))) return "rover.dbc: validator init failed";
    return {};
  }

  bool frame(const char* message, std::initializer_list<std::pair<const char*, double>> values, std::uint8_t& counter,
             std::int64_t t_ns, std::string& line) {
    const MessageDef* m = tables->find(message);
    if (m == nullptr) return false;
    std::vector<SignalValue> v;
    for (const auto& [name, value] : values) {
      const int index = tables->find_signal(*m, name);
      if (index < 0) return false;
      v.push_back(SignalValue{static_cast<std::uint16_t>(index), value});
    }
    hal::CanFrame f{};
    f.time = Timestamp::from_ns(t_ns);
    if (!ok(odometry::encode_frame(*tables, *m, v, f))) return false;
    if (!ok(sealer.seal(f, counter))) return false;
    counter = static_cast<std::uint8_t>((counter + 1) & 0x0F);
    char buf[candump::kMaxLineLength + 1];
    const std::size_t n = candump::format_line(f, "can0", buf, sizeof buf);
    if (n == 0) return false;
    line.assign(buf, n);
    return true;
  }
};

}  // namespace

std::string write_test_recording(const fs::path& dir, const TestRecordingOptions& o) {
  fs::create_directories(dir);
  {
    std::ofstream y(dir / "recording.yaml");
    y << "format: cairn-recording\nversion: 1\nsource:\n  dataset: test\nframes:\n  body: rover x forward\n"
         "  world: start pose\ncan:\n  log: can.log\n  dbc: config/rover.dbc\n";
  }
  const std::int64_t start = o.start_ns;
  const auto end = start + static_cast<std::int64_t>(o.duration_s * 1e9);
  if (o.can) {
    Encoder enc;
    if (std::string e = enc.init(); !e.empty()) return e;
    std::ofstream log(dir / "can.log");
    const double ticks_per_m = 4096.0 / (2.0 * std::numbers::pi * 0.15);
    double left = 1000.0, right = 16777000.0;  // the right counter rolls over 2^24 during the drive
    std::string line;
    for (std::int64_t t = start; t <= end; t += 5'000'000) {  // 200 Hz gyro, 100 Hz wheels
      const bool wheel_tick = ((t - start) / 5'000'000) % 2 == 0;
      if (wheel_tick) {
        const double v_left = o.speed_mps - 0.5 * o.yaw_rate_radps * 0.60;
        const double v_right = o.speed_mps + 0.5 * o.yaw_rate_radps * 0.60;
        if (t > start) {
          left += v_left * 0.01 * ticks_per_m;
          right += v_right * 0.01 * ticks_per_m;
        }
        const auto wrap = [](double x) { return static_cast<double>(static_cast<std::int64_t>(std::llround(x)) & 0xFFFFFF); };
        if (!enc.frame("WHEEL_ENCODERS", {{"LEFT_TICKS", wrap(left)}, {"RIGHT_TICKS", wrap(right)}}, enc.wheel_counter,
                       t, line)) {
          return "cannot encode WHEEL_ENCODERS";
        }
        log << line << "\n";
      }
      if (!enc.frame("GYRO_RATES", {{"GYRO_X", 0.0}, {"GYRO_Y", 0.0}, {"GYRO_Z", o.yaw_rate_radps}}, enc.gyro_counter,
                     t + 1'000'000, line)) {
        return "cannot encode GYRO_RATES";
      }
      log << line << "\n";
    }
  }
  if (o.camera) {
    fs::create_directories(dir / "camera0");
    std::ofstream index(dir / "camera0" / "frames.csv");
    index << "timestamp_ns,filename\n";
    // A texture of random blocks, scrolled as the rover turns: corners that persist from frame to frame.
    std::mt19937 rng(7);
    const int tw = o.width * 2;
    std::vector<std::uint8_t> texture(static_cast<std::size_t>(tw) * static_cast<std::size_t>(o.height));
    for (int by = 0; by < o.height; by += 16) {
      for (int bx = 0; bx < tw; bx += 16) {
        const auto v = static_cast<std::uint8_t>(rng() % 256);
        for (int y = by; y < by + 16 && y < o.height; ++y) {
          for (int x = bx; x < bx + 16 && x < tw; ++x) texture[static_cast<std::size_t>(y) * tw + x] = v;
        }
      }
    }
    std::vector<std::uint8_t> image(static_cast<std::size_t>(o.width) * static_cast<std::size_t>(o.height));
    const auto period = static_cast<std::int64_t>(1e9 / o.camera_rate_hz);
    int k = 0;
    for (std::int64_t t = start + period / 2; t <= end; t += period, ++k) {
      const int shift = (k * 3) % o.width;
      for (int y = 0; y < o.height; ++y) {
        for (int x = 0; x < o.width; ++x) {
          image[static_cast<std::size_t>(y) * o.width + x] = texture[static_cast<std::size_t>(y) * tw + x + shift];
        }
      }
      char name[32];
      std::snprintf(name, sizeof name, "%06d.pgm", k);
      if (!ok(replay::write_pgm8((dir / "camera0" / name).c_str(), o.width, o.height, image))) {
        return std::string("cannot write ") + name;
      }
      index << t << "," << name << "\n";
    }
  }
  return {};
}

}  // namespace cairn::test
