#pragma once
// Private helpers of the frame pipeline that its stage files share (rover_slam.cpp, rover_slam_lost_mode.cpp,
// rover_slam_landmark_creation.cpp).
#include <cstddef>

#include <Eigen/Core>

#include "cairn/core/point_quaternion.hpp"
#include "cairn/estimation/ekf_state.hpp"
#include "cairn/estimation/state_layout.hpp"
#include "cairn/vision/feature_extractor.hpp"

namespace cairn::slam {

inline Eigen::Vector2d feature_z(const vision::FeatureFrame& f, int i) noexcept {
  const vision::Feature& ft = f.features[static_cast<std::size_t>(i)];
  return {static_cast<double>(ft.x), static_cast<double>(ft.y)};
}

inline PointQuaternion landmark_pose(const estimation::EkfState& state, int offset) noexcept {
  PointQuaternion land;
  land.t = state.segment<3>(offset + estimation::rigid_body::kPosition);
  land.q = state.segment<4>(offset + estimation::rigid_body::kQuaternion);
  return land;
}

}  // namespace cairn::slam
