#pragma once
// The landmark table: one entry per landmark with a stable id, its type, its place in the state, its
// bookkeeping (hits and misses) and a descriptor slot. Entries are kept in state order, so removing a
// landmark shifts the later entries down and their offsets by the removed width (no allocation).
#include <array>
#include <cstdint>
#include <span>

#include "cairn/estimation/state_layout.hpp"

namespace cairn::estimation {

struct Descriptor {
  std::uint32_t feature_id = 0;  // association key when known (simulation), else 0
  std::uint16_t length = 0;      // used entries of values
  std::array<float, kDescriptorDim> values{};
};

struct LandmarkEntry {
  LandmarkId id = kInvalidLandmarkId;
  LandmarkType type = LandmarkType::kXyz;
  int offset = 0;               // first state index
  std::uint32_t hits = 0;       // frames in which it was observed (accepted by the gate)
  std::uint32_t misses = 0;     // frames in which it was expected but not observed
  std::uint32_t consecutive_misses = 0;
  std::uint32_t created_frame = 0;
  std::uint32_t last_hit_frame = 0;
  int rigid_body_slot = -1;     // index into RigidBodyPool for rigid bodies, else -1
  bool held = false;            // an ID landmark whose sightings are not used yet (EstimatorConfig::release_sigma_ratio)
  double held_rho = 0.0;        // while held: the last two-view triangulation's ρ along the first ray
  double held_sigma = 0.0;      // and its σ (telemetry and tests)
  Descriptor descriptor;

  [[nodiscard]] int dim() const noexcept { return landmark_dim(type); }
  [[nodiscard]] bool confirmed(std::uint32_t confirm_hits) const noexcept { return hits >= confirm_hits; }
};

class LandmarkTable {
 public:
  void clear() noexcept { count_ = 0; }
  [[nodiscard]] int size() const noexcept { return count_; }
  [[nodiscard]] bool full() const noexcept { return count_ >= kMaxLandmarks; }
  [[nodiscard]] std::span<const LandmarkEntry> entries() const noexcept { return {entries_.data(), static_cast<std::size_t>(count_)}; }
  [[nodiscard]] std::span<LandmarkEntry> entries() noexcept { return {entries_.data(), static_cast<std::size_t>(count_)}; }
  [[nodiscard]] const LandmarkEntry& at(int index) const noexcept { return entries_[static_cast<std::size_t>(index)]; }
  [[nodiscard]] LandmarkEntry& at(int index) noexcept { return entries_[static_cast<std::size_t>(index)]; }

  // Index of the entry with this id, or -1. Linear over ≤ kMaxLandmarks entries.
  [[nodiscard]] int find(LandmarkId id) const noexcept {
    for (int i = 0; i < count_; ++i) {
      if (entries_[static_cast<std::size_t>(i)].id == id) return i;
    }
    return -1;
  }
  // Appends at the end of the state (offset given by the caller, who grows the state by dim()).
  [[nodiscard]] LandmarkEntry* append(LandmarkType type, int offset) noexcept {
    if (full()) return nullptr;
    LandmarkEntry& e = entries_[static_cast<std::size_t>(count_++)];
    e = LandmarkEntry{};
    e.id = next_id_++;
    if (next_id_ == kInvalidLandmarkId) next_id_ = 1;
    e.type = type;
    e.offset = offset;
    return &e;
  }
  // Removes entry `index` and moves every later offset down by its width (the state was compacted alike).
  void remove(int index) noexcept {
    const int w = entries_[static_cast<std::size_t>(index)].dim();
    for (int i = index; i + 1 < count_; ++i) {
      entries_[static_cast<std::size_t>(i)] = entries_[static_cast<std::size_t>(i + 1)];
      entries_[static_cast<std::size_t>(i)].offset -= w;
    }
    --count_;
  }
  // The landmark at `index` changed width in place (ID → XYZ); later offsets move by the difference.
  void change_type(int index, LandmarkType type) noexcept {
    const int delta = landmark_dim(type) - entries_[static_cast<std::size_t>(index)].dim();
    entries_[static_cast<std::size_t>(index)].type = type;
    for (int i = index + 1; i < count_; ++i) entries_[static_cast<std::size_t>(i)].offset += delta;
  }
  [[nodiscard]] int count(LandmarkType type) const noexcept {
    int n = 0;
    for (int i = 0; i < count_; ++i) n += entries_[static_cast<std::size_t>(i)].type == type ? 1 : 0;
    return n;
  }

 private:
  std::array<LandmarkEntry, kMaxLandmarks> entries_{};
  int count_ = 0;
  LandmarkId next_id_ = 1;
};

}  // namespace cairn::estimation
