// Rigid-body creation of the frame pipeline (spec §3, §9.5–§9.6): spatial clusters of confirmed XYZ points,
// varIndex inside the cluster, fusion of at most one body per frame.
#include "cairn/slam/rover_slam.hpp"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <span>

namespace cairn::slam {
using namespace estimation;  // the filter this pipeline drives

void RoverSlam::create_rigid_body() noexcept {
  if (!config_.rigid_bodies || !estimator_.creation_enabled()) return;
  const LandmarkTable& table = estimator_.landmarks();
  if (table.count(LandmarkType::kRigidBody) >= std::min(config_.max_rigid_bodies, kMaxRigidBodies)) {
    // Full: the body seen least recently makes room if it has not been seen for a while (a rover drives on; the
    // paper's bodies are permanent because its camera keeps coming back).
    int oldest = -1;
    for (int i = 0; i < table.size(); ++i) {
      if (table.at(i).type != LandmarkType::kRigidBody) continue;
      if (oldest < 0 || table.at(i).last_hit_frame < table.at(oldest).last_hit_frame) oldest = i;
    }
    const std::uint32_t stale = 2 * config_.estimator.delete_after_misses;
    if (oldest < 0 || table.at(oldest).last_hit_frame + stale >= estimator_.frame()) return;
    if (!ok(estimator_.remove_landmark(table.at(oldest).id))) return;
    ++health_.evicted;
    prune_descriptor_tables();
  }
  const RigidBodyGenerationConfig& gen = config_.rigid_body.generation;
  const EkfState& state = estimator_.state();
  const int confirmed = estimator_.confirmed_xyz_points(rb_workspace_.candidates);
  // Candidates: confirmed XYZ points whose position is known well enough to be part of a body's shape.
  int k = 0;
  const double max_var = config_.max_point_sigma_m * config_.max_point_sigma_m;
  for (int i = 0; i < confirmed; ++i) {
    const LandmarkEntry* e = estimator_.landmark(rb_workspace_.candidates[static_cast<std::size_t>(i)]);
    if (e == nullptr || point_descriptor(e->id) == nullptr) continue;
    const Eigen::Matrix3d p = state.cov_block<3, 3>(e->offset, e->offset);
    if (!(p.diagonal().maxCoeff() <= max_var)) continue;
    cluster_ids_[static_cast<std::size_t>(k)] = e->id;
    cluster_positions_[static_cast<std::size_t>(k)] = state.segment<3>(e->offset);
    cluster_offsets_[static_cast<std::size_t>(k)] = e->offset;
    ++k;
  }
  health_.last_rigid_body_candidates = static_cast<std::uint32_t>(k);
  if (k < gen.window) return;
  const CovarianceView pv = CovarianceView::lower(state.cov_data(), state.leading_dimension(), state.dim());
  const double r2 = config_.cluster_radius_m * config_.cluster_radius_m;
  const int seeds = std::min(config_.cluster_seeds_per_frame, k);
  RigidBodyLifecycleWorkspace& ws = rb_workspace_;
  for (int sd = 0; sd < seeds; ++sd) {
    const int seed = (cluster_cursor_ + sd) % k;
    const Eigen::Vector3d centre = cluster_positions_[static_cast<std::size_t>(seed)];
    int n = 0;
    for (int i = 0; i < k; ++i) {
      if ((cluster_positions_[static_cast<std::size_t>(i)] - centre).squaredNorm() > r2) continue;
      ws.candidates[static_cast<std::size_t>(n)] = cluster_ids_[static_cast<std::size_t>(i)];
      ws.positions[static_cast<std::size_t>(n)] = cluster_positions_[static_cast<std::size_t>(i)];
      ws.offsets[static_cast<std::size_t>(n)] = cluster_offsets_[static_cast<std::size_t>(i)];
      ++n;
    }
    if (n < gen.window) continue;
    ++health_.rigid_body_clusters;
    // The best window of the cluster whatever its index (telemetry shows how close clusters come), then the
    // threshold test of §3.
    RigidBodyGenerationConfig any = gen;
    any.threshold = std::numeric_limits<double>::max();
    if (!ok(select_rigid_body_group(std::span<const Eigen::Vector3d>(ws.positions.data(), static_cast<std::size_t>(n)),
                                    std::span<const int>(ws.offsets.data(), static_cast<std::size_t>(n)), pv, any,
                                    ws.group))) {
      ++health_.rigid_body_rejected;
      continue;
    }
    health_.last_rigid_body_var_index = ws.group.var_index;
    if (!(ws.group.var_index < gen.threshold)) {
      ++health_.rigid_body_rejected;
      continue;
    }
    BodyDescriptors* slot = nullptr;
    for (BodyDescriptors& bd : body_descriptors_) {
      if (bd.id == kInvalidLandmarkId) {
        slot = &bd;
        break;
      }
    }
    if (slot == nullptr) return;
    // The members' binary descriptors (this side table's, the estimator's entries hold none) become the body's.
    const int m = ws.group.count;
    BodyDescriptors descriptors;
    descriptors.count = m;
    for (int w = 0; w < m; ++w) {
      const int i =
          point_descriptor_index(ws.candidates[static_cast<std::size_t>(ws.group.members[static_cast<std::size_t>(w)])]);
      const PointDescriptor none{};
      const PointDescriptor& d = i >= 0 ? point_descriptors_[static_cast<std::size_t>(i)] : none;
      descriptors.descriptors[static_cast<std::size_t>(w)] = d.descriptor;
      descriptors.recent[static_cast<std::size_t>(w)] = d.recent;
    }
    const Result<LandmarkId> id = fuse_group_into_rigid_body(estimator_, config_.rigid_body.fusion, pv, ws);
    if (!id.ok()) {
      ++health_.rigid_body_rejected;
      continue;
    }
    *slot = descriptors;
    slot->id = id.value();
    ++health_.rigid_bodies_created;
    cluster_cursor_ = (seed + 1) % k;
    prune_descriptor_tables();
    return;
  }
  cluster_cursor_ = (cluster_cursor_ + seeds) % k;
}
}  // namespace cairn::slam
