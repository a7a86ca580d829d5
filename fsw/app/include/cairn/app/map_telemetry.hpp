#pragma once
// MapTelemetrySender: the map packet (APID 0x104, docs/telemetry-icd.md §6b) from the estimator's landmark table.
// Once a second it copies the landmark table's positions (one instant: a fixed buffer of kMaxLandmarks entries) and
// then gives one chunk (kMapEntriesPerChunk landmarks) per call, so that a 512-landmark map goes out as 22 packets
// spread over the telemetry task's runs instead of one burst. No heap; loops are bounded by kMaxLandmarks.
#include <array>
#include <cstdint>

#include "cairn/core/time.hpp"
#include "cairn/estimation/estimator.hpp"
#include "cairn/telemetry/packets.hpp"

namespace cairn::app {

// Map-frame position of a landmark: its point (XYZ), its inverse-depth point, or a rigid body's origin.
[[nodiscard]] Eigen::Vector3d landmark_position(const estimation::EkfState& x,
                                                const estimation::LandmarkEntry& l) noexcept;

class MapTelemetrySender {
 public:
  explicit MapTelemetrySender(Duration period = Duration::from_seconds(1.0)) noexcept : period_(period) {}
  // True when `out` holds the next chunk to send at `now`.
  [[nodiscard]] bool next(const estimation::Estimator& estimator, Timestamp now, telemetry::MapTelemetry& out) noexcept;
  [[nodiscard]] std::uint32_t snapshots() const noexcept { return snapshot_; }

 private:
  Duration period_;
  bool started_ = false;
  Timestamp next_snapshot_{};
  std::uint32_t snapshot_ = 0;
  std::uint16_t chunk_ = 0;
  std::uint16_t chunk_count_ = 0;  // 0: no snapshot in progress
  std::uint16_t landmarks_ = 0;
  std::array<telemetry::MapEntry, estimation::kMaxLandmarks> snapshot_entries_{};
};

}  // namespace cairn::app
