#pragma once
// The ground's telemetry dictionary: one table of every field of the pose, health and event packets
// (docs/telemetry-icd.md §4-6) with its units and limits, plus the ground's own link counters. The Open MCT station
// gets it as JSON, and the same table turns a decoded packet into values, so the page and the decoder cannot drift.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cairn/ground/ground_station.hpp"
#include "cairn/telemetry/decoder.hpp"

namespace cairn::ground {

enum class Packet : std::uint8_t { kPose, kHealth, kEvent, kMap, kGround };
inline constexpr std::size_t kPacketKinds = 5;
[[nodiscard]] const char* to_string(Packet p) noexcept;

// What a value is read from: a decoded packet, or (for Packet::kGround) the station's counters.
struct ValueSource {
  const telemetry::DecodedPacket* packet = nullptr;
  const GroundSummary* ground = nullptr;
  bool link_up = false;
};

struct DictionaryPoint {
  std::string key;        // unique, e.g. "pose.position_x", "health.task3_max"
  std::string name;       // for people, e.g. "position x", "task 3 max"
  std::string icd_field;  // the field column of the ICD table this point comes from ("task i max" for every slot)
  std::string units;      // SI symbol or "" for counts and codes
  Packet packet = Packet::kPose;
  std::string format = "float";  // "float", "integer", "enum", or "array" (a map entry column: in "entries")
  std::optional<double> warn_low, warn_high;  // limits where the ICD gives them (inclusive bounds of "normal")
  std::vector<std::pair<int, std::string>> enumerations;  // value -> name, for "enum"
  std::function<double(const ValueSource&)> read;
};

// Every point, in packet order and then ICD order. Built once.
[[nodiscard]] const std::vector<DictionaryPoint>& telemetry_dictionary();
// The points of one packet, as indices into telemetry_dictionary().
[[nodiscard]] const std::vector<std::size_t>& points_of(Packet p);
// Event names (docs/telemetry-icd.md §6), "event N" for an id the table does not know.
[[nodiscard]] std::string event_name(std::uint16_t id);
[[nodiscard]] const std::vector<std::pair<int, std::string>>& event_names();
// The map packet's landmarks as JSON: "entries":[[id,type,x,y,z],...] (type: 0 inverse depth, 1 XYZ, 2 rigid body).
[[nodiscard]] std::string map_entries_json(const telemetry::MapTelemetry& map);
// The whole dictionary as the station's JSON: {"packets": {...}, "points": [...], "events": [...]}.
[[nodiscard]] nlohmann::json dictionary_json();

}  // namespace cairn::ground
