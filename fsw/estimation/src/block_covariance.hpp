#pragma once
// Private helper of the block updates (ekf_update.cpp, range_bearing_measurement.cpp): the covariance of the
// state columns a measurement block depends on, gathered in the order of the block's columns of H.
#include <cstddef>

#include <Eigen/Core>

#include "cairn/estimation/ekf_state.hpp"
#include "cairn/estimation/measurement_block.hpp"

namespace cairn::estimation {

using BlockCovariance = Eigen::Matrix<double, MeasurementBlock::kMaxColumns, MeasurementBlock::kMaxColumns>;

// P_ss(ci, cj) = P(state column of block column ci, state column of block column cj), for ci, cj < total_width().
inline void gather_block_covariance(const EkfState& state, const MeasurementBlock& b, BlockCovariance& pss) noexcept {
  int ci = 0;
  for (int sa = 0; sa < b.segment_count; ++sa) {
    const auto& a = b.segments[static_cast<std::size_t>(sa)];
    for (int i = 0; i < a.width; ++i, ++ci) {
      int cj = 0;
      for (int sb = 0; sb < b.segment_count; ++sb) {
        const auto& c = b.segments[static_cast<std::size_t>(sb)];
        for (int j = 0; j < c.width; ++j, ++cj) pss(ci, cj) = state.cov(a.offset + i, c.offset + j);
      }
    }
  }
}

}  // namespace cairn::estimation
