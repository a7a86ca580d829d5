#include "cairn/app/fault_config.hpp"

#include <vector>

#include "cairn/app/config_reader.hpp"

namespace cairn::app {
namespace {

constexpr double kMaxSeconds = 1e7;

void read_windows(ConfigNode& node, std::string_view key, std::array<fault::Window, fault::kMaxWindows>& out) {
  if (!node.has(key)) return;
  const std::vector<double> v = node.numbers(key, -1, -kMaxSeconds, kMaxSeconds);
  if (v.size() % 2 != 0 || v.size() > 2 * out.size()) {
    node.error(key, "expected pairs [start_s, duration_s, ...], at most " + std::to_string(out.size()) + " of them");
    return;
  }
  for (std::size_t i = 0; i + 1 < v.size(); i += 2) {
    if (v[i + 1] <= 0.0) node.error(key, "a window's duration must be positive");
    out[i / 2] = {v[i], v[i + 1]};
  }
}

void read_jumps(ConfigNode& node, std::string_view key, std::array<fault::TimeJump, fault::kMaxWindows>& out) {
  if (!node.has(key)) return;
  const std::vector<double> v = node.numbers(key, -1, -kMaxSeconds, kMaxSeconds);
  if (v.size() % 3 != 0 || v.size() > 3 * out.size()) {
    node.error(key, "expected triples [start_s, duration_s, offset_s, ...], at most " + std::to_string(out.size()));
    return;
  }
  for (std::size_t i = 0; i + 2 < v.size(); i += 3) {
    if (v[i + 1] <= 0.0) node.error(key, "a jump's duration must be positive");
    out[i / 3] = {{v[i], v[i + 1]}, v[i + 2]};
  }
}

double probability(ConfigNode& node, std::string_view key) { return node.number_or(key, 0.0, 0.0, 1.0); }

bool read(ConfigFile& file, FaultConfig& out, std::string& error) {
  ConfigNode root = file.root();
  (void)root.choice("format", {"cairn-faults"});
  (void)root.integer("version", 1, 1);
  const auto seed = static_cast<std::uint64_t>(root.integer_or("seed", 1, 0, INT64_MAX));
  if (root.has("can")) {
    ConfigNode c = root.section("can");
    out.can_enabled = true;
    out.can.seed = seed;
    read_windows(c, "silence", out.can.silence);
    read_windows(c, "burst", out.can.burst);
    read_jumps(c, "time_jumps", out.can.time_jumps);
    out.can.corrupt_checksum = probability(c, "corrupt_checksum");
    out.can.corrupt_counter = probability(c, "corrupt_counter");
    out.can.wrong_dlc = probability(c, "wrong_dlc");
    out.can.unknown_id = probability(c, "unknown_id");
    out.can.duplicate = probability(c, "duplicate");
    out.can.reorder = probability(c, "reorder");
    c.finish();
  }
  if (root.has("camera")) {
    ConfigNode c = root.section("camera");
    out.camera_enabled = true;
    out.camera.seed = seed + 1;  // the camera's draws do not follow the bus's
    out.camera.drop = probability(c, "drop");
    read_windows(c, "dropped", out.camera.dropped);
    read_windows(c, "frozen", out.camera.frozen);
    read_windows(c, "black", out.camera.black);
    read_windows(c, "saturated", out.camera.saturated);
    read_jumps(c, "time_jumps", out.camera.time_jumps);
    c.finish();
  }
  if (root.has("clock")) {
    ConfigNode c = root.section("clock");
    out.clock_enabled = true;
    read_jumps(c, "jumps", out.clock_jumps);
    c.finish();
  }
  if (root.has("link")) {
    ConfigNode c = root.section("link");
    out.link_enabled = true;
    read_windows(c, "down", out.link_down);
    c.finish();
  }
  if (root.has("decoded")) {
    ConfigNode c = root.section("decoded");
    out.decoded_enabled = true;
    out.decoded.seed = seed + 2;
    read_windows(c, "windows", out.decoded.windows);
    out.decoded.gyro_nan = probability(c, "gyro_nan");
    out.decoded.gyro_inf = probability(c, "gyro_inf");
    out.decoded.gyro_huge = probability(c, "gyro_huge");
    out.decoded.wheel_huge = probability(c, "wheel_huge");
    c.finish();
  }
  root.finish();
  if (!file.ok()) {
    error = file.error();
    return false;
  }
  return true;
}

}  // namespace

bool load_fault_config(const std::string& path, FaultConfig& out, std::string& error) {
  ConfigFile file(path);
  if (!file.ok()) {
    error = file.error();
    return false;
  }
  return read(file, out, error);
}

bool parse_fault_config(std::string_view text, const std::string& filename, FaultConfig& out, std::string& error) {
  ConfigFile file = ConfigFile::from_string(text, filename);
  if (!file.ok()) {
    error = file.error();
    return false;
  }
  return read(file, out, error);
}

}  // namespace cairn::app
