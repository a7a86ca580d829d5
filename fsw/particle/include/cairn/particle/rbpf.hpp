#pragma once
// The RBPF of seed 004 ("Managing data association in visual SLAM using SIFT features",
// ../shared/spec/related-seed-systems.md §4, "the digest") as a configuration of the one particle filter of
// fastslam2.hpp: the two share particles, landmark EKFs, weights, resampling and the candidate pool, and differ
// in what is set here.
//   - FastSLAM 1.0: the pose is drawn from the motion model (Proposal::kMotionModel), the detections weight by
//     Eq. 3.2 at the draw (the product over detections, in log form);
//   - tracking before integration (§4.2.4): a feature enters the filter once tracked for more than 5 frames
//     (nz_min = 5: integrated at its 6th measurement), with the descriptor statistics of its track;
//   - class-based association (§4.2.3) inside the geometric χ² gate (§4.4 item 2): a landmark's model is the
//     mean and per-element variance of its examples, matched by Eq. 4.2 from `kRbpfTrackFrames + 1` examples
//     (every landmark has them when it enters) and by Eq. 4.1 before, i.e. along the track, where consecutive
//     views differ little.
// Detections without a descriptor (range-bearing recordings) fall back to the shared filter's rules: a key is
// the association, none means maximum likelihood among the gated landmarks.
#include "cairn/particle/fastslam2.hpp"

namespace cairn::particle {

inline constexpr int kRbpfTrackFrames = 5;  // digest §4.2.4: "tracked for more than 5 frames"

// `base` supplies M, capacities, sensor, seed, gates and the perceptual range; `descriptor_dim` is the length
// of the detections' descriptors (0: none).
[[nodiscard]] inline FastSlamConfig rbpf_config(FastSlamConfig base, int descriptor_dim) noexcept {
  base.proposal = Proposal::kMotionModel;
  base.nz_min = kRbpfTrackFrames;
  DescriptorSettings& d = base.descriptors;
  d.dim = descriptor_dim;
  // Digest §4.3: squared distances of unit-norm SIFT are 0.03-0.06 between consecutive views and 0.3-0.4
  // between distant ones; 0.15 lies between (the paper gives no threshold).
  d.euclidean_max = 0.15;
  if (descriptor_dim > 0) {
    // Digest §4.4: L ~ χ²_dim under the independence model, its 99.9 % quantile (183 for 128); the floor is
    // 0.2 × 1/dim, 1/dim bounding an element's variance over unit-norm descriptors (0.1-0.3 × in the digest).
    d.mahalanobis_max = chi2_quantile_wilson_hilferty(descriptor_dim, 3.090);
    d.variance_floor = 0.2 / static_cast<double>(descriptor_dim);
  }
  d.mahalanobis_min_examples = kRbpfTrackFrames + 1;
  return base;
}

}  // namespace cairn::particle
