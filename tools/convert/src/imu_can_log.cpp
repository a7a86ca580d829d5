#include "imu_can_log.hpp"

#include <fstream>
#include <memory>
#include <stdexcept>

#include "cairn/candump/candump.hpp"
#include "cairn/odometry/dbc.hpp"
#include "cairn/odometry/frame_validator.hpp"

namespace cairn::convert {
namespace {

struct Encoder {
  const odometry::DbcTables& tables;
  const odometry::MessageDef& message;
  std::array<int, 3> axes{};
  int saturated = -1;

  Encoder(const odometry::DbcTables& t, const char* name, const std::array<const char*, 3>& axis_names,
          const char* saturated_name)
      : tables(t), message(find(t, name)) {
    for (std::size_t i = 0; i < 3; ++i) axes[i] = signal(axis_names[i]);
    saturated = signal(saturated_name);
  }
  static const odometry::MessageDef& find(const odometry::DbcTables& t, const char* name) {
    const odometry::MessageDef* m = t.find(name);
    if (m == nullptr) throw std::runtime_error(std::string("DBC has no message ") + name);
    return *m;
  }
  int signal(const char* name) const {
    const int i = tables.find_signal(message, name);
    if (i < 0) throw std::runtime_error(std::string("DBC message ") + message.name.c_str() + " has no signal " + name);
    return i;
  }

  // Values outside the signal's range are clamped and flagged, as the sensor itself would report them.
  hal::CanFrame encode(const std::array<double, 3>& v) const {
    std::array<odometry::SignalValue, 4> values{};
    bool clipped = false;
    for (std::size_t i = 0; i < 3; ++i) {
      const odometry::SignalDef& s = tables.signals[static_cast<std::size_t>(axes[i])];
      double x = v[i];
      if (x > s.maximum) { x = s.maximum; clipped = true; }
      if (x < s.minimum) { x = s.minimum; clipped = true; }
      values[i] = {static_cast<std::uint16_t>(axes[i]), x};
    }
    values[3] = {static_cast<std::uint16_t>(saturated), clipped ? 1.0 : 0.0};
    hal::CanFrame f;
    if (!ok(odometry::encode_frame(tables, message, values, f))) {
      throw std::runtime_error(std::string("cannot encode ") + message.name.c_str());
    }
    return f;
  }
};

}  // namespace

std::size_t write_imu_can_log(const std::vector<ImuSample>& samples, const std::filesystem::path& dbc,
                              const std::filesystem::path& out_path) {
  auto tables = std::make_unique<odometry::DbcTables>();
  odometry::DbcParseError error;
  odometry::DbcParseOptions whole_file;  // a ground tool: tables sized to the file, not to the flight maxima
  whole_file.sizing = odometry::DbcSizing::kWholeFile;
  if (!ok(odometry::load_dbc(dbc.string().c_str(), *tables, error, whole_file))) {
    throw std::runtime_error(dbc.string() + ":" + std::to_string(error.line) + ": " + error.message.data());
  }
  odometry::FrameValidator sealer;
  if (!ok(sealer.init(*tables))) throw std::runtime_error(dbc.string() + ": messages lack COUNTER/CHECKSUM");
  const Encoder gyro(*tables, "GYRO_RATES", {"GYRO_X", "GYRO_Y", "GYRO_Z"}, "GYRO_SATURATED");
  const Encoder accel(*tables, "ACCELERATION", {"ACCEL_X", "ACCEL_Y", "ACCEL_Z"}, "ACCEL_SATURATED");

  std::ofstream out(out_path, std::ios::binary);
  if (!out) throw std::runtime_error(out_path.string() + ": cannot write");
  // 6 fraction digits: the candump format every can-utils version reads (bookworm's canplayer needs it).
  candump::LineDetails details;
  details.fraction_digits = 6;
  std::array<char, candump::kMaxLineLength + 1> line{};
  std::size_t frames = 0;
  std::uint8_t counter = 0;
  for (const ImuSample& s : samples) {
    // Rounded to the microsecond, the log's resolution.
    const Timestamp t = Timestamp::from_ns((s.time_ns + 500) / 1000 * 1000);
    for (const Encoder* e : {&gyro, &accel}) {
      hal::CanFrame f = e->encode(e == &gyro ? s.gyro : s.accel);
      f.time = t;
      // COUNTER is the IMU sample counter (rover.dbc): one value per sample for both messages.
      if (!ok(sealer.seal(f, counter))) throw std::runtime_error("cannot seal a frame");
      const std::size_t n = candump::format_line(f, "can0", line.data(), line.size(), &details);
      if (n == 0) throw std::runtime_error("cannot format a candump line");
      out.write(line.data(), static_cast<std::streamsize>(n));
      out.put('\n');
      ++frames;
    }
    counter = static_cast<std::uint8_t>((counter + 1) & 0x0F);
  }
  if (!out) throw std::runtime_error(out_path.string() + ": write failed");
  return frames;
}

}  // namespace cairn::convert
