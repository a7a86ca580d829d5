#include "cairn/app/map_telemetry.hpp"

#include <algorithm>

#include "cairn/estimation/point_measurement.hpp"

namespace cairn::app {

Eigen::Vector3d landmark_position(const estimation::EkfState& x, const estimation::LandmarkEntry& l) noexcept {
  switch (l.type) {
    case estimation::LandmarkType::kXyz: return x.segment<3>(l.offset);
    case estimation::LandmarkType::kInverseDepth: return estimation::inverse_depth_point(x.segment<6>(l.offset));
    case estimation::LandmarkType::kRigidBody: return x.segment<3>(l.offset);  // the body frame's origin
  }
  return Eigen::Vector3d::Zero();
}

namespace {

telemetry::MapLandmarkType map_type(estimation::LandmarkType t) noexcept {
  switch (t) {
    case estimation::LandmarkType::kInverseDepth: return telemetry::MapLandmarkType::kInverseDepth;
    case estimation::LandmarkType::kXyz: return telemetry::MapLandmarkType::kXyz;
    case estimation::LandmarkType::kRigidBody: return telemetry::MapLandmarkType::kRigidBody;
  }
  return telemetry::MapLandmarkType::kXyz;
}

}  // namespace

bool MapTelemetrySender::next(const estimation::Estimator& estimator, Timestamp now,
                              telemetry::MapTelemetry& out) noexcept {
  if (chunk_count_ == 0) {
    if (started_ && now.ns < next_snapshot_.ns) return false;
    started_ = true;
    next_snapshot_ = Timestamp{now.ns + period_.ns};
    ++snapshot_;
    const auto entries = estimator.landmarks().entries();
    const estimation::EkfState& x = estimator.state();
    landmarks_ = static_cast<std::uint16_t>(std::min(entries.size(), snapshot_entries_.size()));
    for (std::size_t i = 0; i < landmarks_; ++i) {
      telemetry::MapEntry& e = snapshot_entries_[i];
      e.id = entries[i].id;
      e.type = map_type(entries[i].type);
      const Eigen::Vector3d p = landmark_position(x, entries[i]);
      e.position = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
    }
    chunk_count_ = static_cast<std::uint16_t>(
        std::max<std::size_t>(1, (landmarks_ + telemetry::kMapEntriesPerChunk - 1) / telemetry::kMapEntriesPerChunk));
    chunk_ = 0;
  }
  out = telemetry::MapTelemetry{};
  out.time = now;
  out.snapshot = snapshot_;
  out.chunk = chunk_;
  out.chunk_count = chunk_count_;
  out.landmarks = landmarks_;
  const std::size_t first = static_cast<std::size_t>(chunk_) * telemetry::kMapEntriesPerChunk;
  const std::size_t end = std::min<std::size_t>(landmarks_, first + telemetry::kMapEntriesPerChunk);
  for (std::size_t i = first; i < end; ++i) out.entries[out.entry_count++] = snapshot_entries_[i];
  if (++chunk_ >= chunk_count_) chunk_count_ = 0;
  return true;
}

}  // namespace cairn::app
