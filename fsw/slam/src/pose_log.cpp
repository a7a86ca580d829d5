#include "cairn/slam/pose_log.hpp"

#include <cstdio>

namespace cairn::slam {

Status PoseLog::init(std::size_t capacity) {
  if (capacity == 0) return Status::kConfig;
  poses_ = std::make_unique<LoggedPose[]>(capacity);
  capacity_ = capacity;
  size_ = 0;
  dropped_ = 0;
  return Status::kOk;
}

void PoseLog::push(Timestamp time, const PointQuaternion& eta_map_body) noexcept {
  if (size_ == capacity_) {
    ++dropped_;
    return;
  }
  poses_[size_++] = LoggedPose{time, eta_map_body};
}

bool PoseLog::write_tum(const std::string& path) const {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  for (std::size_t i = 0; i < size_; ++i) {
    const LoggedPose& p = poses_[i];
    const std::int64_t abs_ns = p.time.ns < 0 ? -p.time.ns : p.time.ns;
    std::fprintf(f, "%s%lld.%09lld %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", p.time.ns < 0 ? "-" : "",
                 static_cast<long long>(abs_ns / 1'000'000'000), static_cast<long long>(abs_ns % 1'000'000'000),
                 p.eta_map_body.t.x(), p.eta_map_body.t.y(), p.eta_map_body.t.z(), p.eta_map_body.q[1],
                 p.eta_map_body.q[2], p.eta_map_body.q[3], p.eta_map_body.q[0]);
  }
  return std::fclose(f) == 0;
}

}  // namespace cairn::slam
