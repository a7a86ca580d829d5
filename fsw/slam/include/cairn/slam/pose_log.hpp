#pragma once
// The estimated body pose after every fused camera frame, kept in a buffer sized at init and written as a TUM
// trajectory at exit ("t x y z qx qy qz qw", the map frame; cairn-eval reads it). cairn-fsw --trajectory and
// cairn-slam --out both write through this, so equal estimates give byte-equal files.
#include <cstdint>
#include <memory>
#include <string>

#include "cairn/core/point_quaternion.hpp"
#include "cairn/core/status.hpp"
#include "cairn/core/time.hpp"

namespace cairn::slam {

struct LoggedPose {
  Timestamp time{};
  PointQuaternion eta_map_body{};
};

class PoseLog {
 public:
  // Allocates room for `capacity` poses (init only). kConfig for a capacity of 0.
  [[nodiscard]] Status init(std::size_t capacity);
  // Appends one pose; a full log counts the pose as dropped instead (no heap).
  void push(Timestamp time, const PointQuaternion& eta_map_body) noexcept;
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  [[nodiscard]] std::size_t capacity() const noexcept { return capacity_; }
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_; }
  [[nodiscard]] const LoggedPose& at(std::size_t i) const noexcept { return poses_[i]; }
  // Exit only (stdio). False when the file cannot be written.
  [[nodiscard]] bool write_tum(const std::string& path) const;

 private:
  std::unique_ptr<LoggedPose[]> poses_;
  std::size_t capacity_ = 0;
  std::size_t size_ = 0;
  std::uint64_t dropped_ = 0;
};

}  // namespace cairn::slam
