// The vectorised update loops (fsw/estimation/src/update_kernels.*) must give results bit-identical to the
// scalar loops they replaced: other engineers' measurements (rover demo, MRCLAM, the paper table) were taken with
// the scalar code, and the flight build may pick either clone. This test keeps a scalar reference of the
// prediction transform, P Hᵀ, S, the Cholesky, X = P Hᵀ L⁻ᵀ, the mean and diagonal updates and the quaternion
// normalisation (the code as it was before the kernels), runs both on random filters of XYZ and rigid-body
// widths with random blocks of 1–7 rows and 1–3 segments, and compares every byte of the mean and of the lower
// covariance.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "cairn/core/point_quaternion.hpp"
#include "cairn/estimation/constant_velocity_model.hpp"
#include "cairn/estimation/ekf_state.hpp"
#include "cairn/estimation/ekf_update.hpp"
#include "cairn/estimation/symmetric_rank_update.hpp"

namespace cairn::estimation {
namespace {

// A plain copy of the filter's mean and lower-triangle covariance (same leading dimension as the state).
struct Reference {
  int n = 0;
  int ld = 0;
  std::vector<double> x, p;

  void load(EkfState& s) {
    n = s.dim();
    ld = s.leading_dimension();
    x.assign(s.mean_data(), s.mean_data() + n);
    p.assign(s.cov_data(), s.cov_data() + static_cast<std::ptrdiff_t>(ld) * n);
  }
  double& at(int i, int j) { return p[static_cast<std::size_t>(j) * static_cast<std::size_t>(ld) + static_cast<std::size_t>(i)]; }
  double cov(int i, int j) { return i >= j ? at(i, j) : at(j, i); }

  // EkfState::transform_block as it was (w_new == w_old here).
  void transform_block(int offset, int w, const Eigen::MatrixXd& j, const double* x_new, const Eigen::MatrixXd* q) {
    double v[32];
    for (int c = 0; c < offset; ++c) {
      double* col = &at(offset, c);
      for (int k = 0; k < w; ++k) v[k] = col[k];
      for (int i = 0; i < w; ++i) {
        double s = 0.0;
        for (int k = 0; k < w; ++k) s += j(i, k) * v[k];
        col[i] = s;
      }
    }
    for (int r = offset + w; r < n; ++r) {
      for (int k = 0; k < w; ++k) v[k] = at(r, offset + k);
      for (int i = 0; i < w; ++i) {
        double s = 0.0;
        for (int k = 0; k < w; ++k) s += j(i, k) * v[k];
        at(r, offset + i) = s;
      }
    }
    double b[32 * 32], jb[32 * 32];
    for (int c = 0; c < w; ++c) {
      for (int r = 0; r < w; ++r) b[r + c * w] = cov(offset + r, offset + c);
    }
    for (int c = 0; c < w; ++c) {
      for (int i = 0; i < w; ++i) {
        double s = 0.0;
        for (int k = 0; k < w; ++k) s += j(i, k) * b[k + c * w];
        jb[i + c * w] = s;
      }
    }
    for (int c = 0; c < w; ++c) {
      for (int i = c; i < w; ++i) {
        double s = 0.0;
        for (int k = 0; k < w; ++k) s += jb[i + k * w] * j(c, k);
        if (q != nullptr) s += 0.5 * ((*q)(i, c) + (*q)(c, i));
        at(offset + i, offset + c) = s;
      }
    }
    for (int i = 0; i < w; ++i) x[static_cast<std::size_t>(offset + i)] = x_new[i];
  }

  void accumulate_p_ht(const MeasurementBlock::Segment& seg, const double* h, int h_ld, int d, double* out, int out_ld) {
    const int off = seg.offset, w = seg.width;
    double pv[32];
    for (int r = 0; r < n; ++r) {
      if (r < off) {
        const double* pp = &at(off, r);
        for (int k = 0; k < w; ++k) pv[k] = pp[k];
      } else if (r < off + w) {
        for (int k = 0; k < w; ++k) pv[k] = cov(r, off + k);
      } else {
        for (int k = 0; k < w; ++k) pv[k] = at(r, off + k);
      }
      for (int i = 0; i < d; ++i) {
        double s = 0.0;
        for (int k = 0; k < w; ++k) s += pv[k] * h[i + k * h_ld];
        out[r + static_cast<std::ptrdiff_t>(i) * out_ld] += s;
      }
    }
  }

  void normalize_quaternions(const std::vector<int>& offsets) {
    const int nb = static_cast<int>(offsets.size());
    std::vector<double> j_all(16 * static_cast<std::size_t>(nb));
    for (int b = 0; b < nb; ++b) {
      const double* q = &x[static_cast<std::size_t>(offsets[static_cast<std::size_t>(b)])];
      const double n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
      const double inv = 1.0 / std::sqrt(n2);
      for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) j_all[static_cast<std::size_t>(16 * b + r + 4 * c)] = ((r == c ? 1.0 : 0.0) - q[r] * q[c] / n2) * inv;
      }
    }
    auto row_transform = [](const double* jb, double* p4) {
      const double v0 = p4[0], v1 = p4[1], v2 = p4[2], v3 = p4[3];
      for (int r = 0; r < 4; ++r) p4[r] = jb[r] * v0 + jb[r + 4] * v1 + jb[r + 8] * v2 + jb[r + 12] * v3;
    };
    int next = 0;
    for (int j = 0; j < n;) {
      if (next < nb && j == offsets[static_cast<std::size_t>(next)]) {
        const double* jb = &j_all[static_cast<std::size_t>(16 * next)];
        double bd[16], jbd[16];
        for (int c = 0; c < 4; ++c) {
          for (int r = 0; r < 4; ++r) bd[r + 4 * c] = cov(j + r, j + c);
        }
        for (int c = 0; c < 4; ++c) {
          for (int r = 0; r < 4; ++r) {
            jbd[r + 4 * c] = jb[r] * bd[4 * c] + jb[r + 4] * bd[1 + 4 * c] + jb[r + 8] * bd[2 + 4 * c] + jb[r + 12] * bd[3 + 4 * c];
          }
        }
        for (int c = 0; c < 4; ++c) {
          for (int r = c; r < 4; ++r) {
            at(j + r, j + c) = jbd[r] * jb[c] + jbd[r + 4] * jb[c + 4] + jbd[r + 8] * jb[c + 8] + jbd[r + 12] * jb[c + 12];
          }
        }
        double *c0 = &at(0, j), *c1 = &at(0, j + 1), *c2 = &at(0, j + 2), *c3 = &at(0, j + 3);
        for (int i = j + 4; i < n; ++i) {
          const double v0 = c0[i], v1 = c1[i], v2 = c2[i], v3 = c3[i];
          c0[i] = v0 * jb[0] + v1 * jb[4] + v2 * jb[8] + v3 * jb[12];
          c1[i] = v0 * jb[1] + v1 * jb[5] + v2 * jb[9] + v3 * jb[13];
          c2[i] = v0 * jb[2] + v1 * jb[6] + v2 * jb[10] + v3 * jb[14];
          c3[i] = v0 * jb[3] + v1 * jb[7] + v2 * jb[11] + v3 * jb[15];
        }
        ++next;
        for (int c = 0; c < 4; ++c) {
          double* col = &at(0, j + c);
          for (int b = next; b < nb; ++b) row_transform(&j_all[static_cast<std::size_t>(16 * b)], col + offsets[static_cast<std::size_t>(b)]);
        }
        j += 4;
      } else {
        double* col = &at(0, j);
        for (int b = next; b < nb; ++b) row_transform(&j_all[static_cast<std::size_t>(16 * b)], col + offsets[static_cast<std::size_t>(b)]);
        ++j;
      }
    }
    for (int b = 0; b < nb; ++b) {
      double* q = &x[static_cast<std::size_t>(offsets[static_cast<std::size_t>(b)])];
      const double inv = 1.0 / std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
      for (int k = 0; k < 4; ++k) q[k] *= inv;
    }
  }

  // batched_update steps 2–8 as they were, every block accepted.
  bool update(const std::vector<MeasurementBlock>& blocks, const std::vector<int>& quats) {
    constexpr int kd = MeasurementBlock::kMaxDim;
    int m = 0;
    std::vector<int> row0;
    std::vector<double> y;
    for (const MeasurementBlock& b : blocks) {
      row0.push_back(m);
      for (int i = 0; i < b.dim; ++i) y.push_back(b.residual[i]);
      m += b.dim;
    }
    std::vector<double> pht(static_cast<std::size_t>(n) * m, 0.0);
    for (std::size_t bi = 0; bi < blocks.size(); ++bi) {
      const MeasurementBlock& b = blocks[bi];
      int col = 0;
      for (int s = 0; s < b.segment_count; ++s) {
        const auto& seg = b.segments[static_cast<std::size_t>(s)];
        accumulate_p_ht(seg, b.h.data() + static_cast<std::ptrdiff_t>(col) * kd, kd, b.dim, pht.data() + static_cast<std::ptrdiff_t>(row0[bi]) * n, n);
        col += seg.width;
      }
    }
    const int lds = kMaxMeasurementRows;
    std::vector<double> s(static_cast<std::size_t>(lds) * lds, 0.0);
    for (std::size_t bi = 0; bi < blocks.size(); ++bi) {
      const MeasurementBlock& b = blocks[bi];
      int col = 0;
      for (int sg = 0; sg < b.segment_count; ++sg) {
        const auto& seg = b.segments[static_cast<std::size_t>(sg)];
        for (int j = 0; j < m; ++j) {
          const double* pcol = pht.data() + static_cast<std::ptrdiff_t>(j) * n + seg.offset;
          for (int i = 0; i < b.dim; ++i) {
            double v = 0.0;
            for (int k = 0; k < seg.width; ++k) v += b.h(i, col + k) * pcol[k];
            s[static_cast<std::size_t>(row0[bi] + i + j * lds)] += v;
          }
        }
        col += seg.width;
      }
      for (int j = 0; j < b.dim; ++j) {
        for (int i = 0; i < b.dim; ++i) s[static_cast<std::size_t>(row0[bi] + i + (row0[bi] + j) * lds)] += 0.5 * (b.r(i, j) + b.r(j, i));
        s[static_cast<std::size_t>(row0[bi] + j + (row0[bi] + j) * lds)] += b.s_regularization;
      }
    }
    for (int j = 0; j < m; ++j) {
      for (int i = j + 1; i < m; ++i) {
        double& lo = s[static_cast<std::size_t>(i + j * lds)];
        lo = 0.5 * (lo + s[static_cast<std::size_t>(j + i * lds)]);
      }
    }
    double* a = s.data();
    for (int j = 0; j < m; ++j) {
      double* cj = a + static_cast<std::ptrdiff_t>(j) * lds;
      double d = cj[j];
      for (int k = 0; k < j; ++k) {
        const double l = a[j + static_cast<std::ptrdiff_t>(k) * lds];
        d -= l * l;
      }
      if (!(d > 0.0)) return false;
      const double ljj = std::sqrt(d);
      cj[j] = ljj;
      for (int i = j + 1; i < m; ++i) {
        double v = cj[i];
        for (int k = 0; k < j; ++k) v -= a[i + static_cast<std::ptrdiff_t>(k) * lds] * a[j + static_cast<std::ptrdiff_t>(k) * lds];
        cj[i] = v / ljj;
      }
    }
    for (int k = 0; k < m; ++k) {
      double* xk = pht.data() + static_cast<std::ptrdiff_t>(k) * n;
      for (int l = 0; l < k; ++l) {
        const double lkl = a[k + static_cast<std::ptrdiff_t>(l) * lds];
        const double* xl = pht.data() + static_cast<std::ptrdiff_t>(l) * n;
        for (int r = 0; r < n; ++r) xk[r] -= xl[r] * lkl;
      }
      const double inv = 1.0 / a[k + static_cast<std::ptrdiff_t>(k) * lds];
      for (int r = 0; r < n; ++r) xk[r] *= inv;
    }
    std::vector<double> v(static_cast<std::size_t>(m));
    for (int k = 0; k < m; ++k) {
      double t = y[static_cast<std::size_t>(k)];
      for (int l = 0; l < k; ++l) t -= a[k + static_cast<std::ptrdiff_t>(l) * lds] * v[static_cast<std::size_t>(l)];
      v[static_cast<std::size_t>(k)] = t / a[k + static_cast<std::ptrdiff_t>(k) * lds];
    }
    for (int k = 0; k < m; ++k) {
      const double* xk = pht.data() + static_cast<std::ptrdiff_t>(k) * n;
      for (int r = 0; r < n; ++r) x[static_cast<std::size_t>(r)] += xk[r] * v[static_cast<std::size_t>(k)];
    }
    std::vector<double> diag(static_cast<std::size_t>(n));
    for (int r = 0; r < n; ++r) diag[static_cast<std::size_t>(r)] = at(r, r);
    for (int k = 0; k < m; ++k) {
      const double* xk = pht.data() + static_cast<std::ptrdiff_t>(k) * n;
      for (int r = 0; r < n; ++r) diag[static_cast<std::size_t>(r)] -= xk[r] * xk[r];
    }
    std::vector<double> pack(syrk_pack_size(n, m));
    (void)syrk_lower_subtract(p.data(), ld, pht.data(), n, n, m, pack.data(), diag.data());
    normalize_quaternions(quats);
    return true;
  }
};

// Number of differing bytes between the state and the reference (mean and lower triangle).
int differing_entries(EkfState& s, Reference& r) {
  int bad = 0;
  const int n = s.dim();
  for (int i = 0; i < n; ++i) bad += std::memcmp(s.mean_data() + i, &r.x[static_cast<std::size_t>(i)], sizeof(double)) != 0;
  for (int j = 0; j < n; ++j) {
    for (int i = j; i < n; ++i) {
      const double a = s.cov_data()[static_cast<std::size_t>(j) * static_cast<std::size_t>(s.leading_dimension()) + static_cast<std::size_t>(i)];
      bad += std::memcmp(&a, &r.at(i, j), sizeof(double)) != 0;
    }
  }
  return bad;
}

TEST(UpdateKernels, PredictionUpdateAndNormalisationAreBitIdenticalToTheScalarLoops) {
  int steps = 0, rows_total = 0;
  for (int scene = 0; scene < 6; ++scene) {
    std::mt19937 rng(100 + static_cast<unsigned>(scene));
    std::normal_distribution<double> nd;
    const int w = (scene % 2) ? 7 : 3;
    const int landmarks = scene < 2 ? 9 : (scene < 4 ? 40 : 61);  // n from 40 to 440, odd and even
    const int n = 13 + w * landmarks;
    EkfState state;
    ASSERT_EQ(state.init(n + 5), Status::kOk);
    Eigen::VectorXd x0(n);
    for (int i = 0; i < n; ++i) x0[i] = nd(rng);
    std::vector<int> quats{3};
    for (int l = 0; l < landmarks && w == 7; ++l) quats.push_back(13 + 7 * l + 3);
    const Eigen::MatrixXd a = Eigen::MatrixXd::Random(n, n);
    const Eigen::MatrixXd p0 = 1e-3 * a * a.transpose() + 1e-2 * Eigen::MatrixXd::Identity(n, n);
    ASSERT_EQ(state.reset(x0.data(), view(p0)), Status::kOk);
    Reference ref;
    ref.load(state);
    const ConstantVelocityModel model{ConstantVelocityConfig{3.0, 1.0}};
    MotionPrediction pred;
    pred.x.resize(13);
    pred.f.resize(13, 13);
    pred.q.resize(13, 13);
    UpdateConfig cfg;
    cfg.chi2_gate.fill(1e30);  // every block is applied, as in the reference
    std::uniform_int_distribution<int> pick(0, landmarks - 1);
    for (int step = 0; step < 25; ++step) {
      const Eigen::Map<const Eigen::VectorXd> xr(state.mean_data(), 13);
      ASSERT_EQ(model.predict(xr, MotionInput{}, 1.0 / 15, pred), Status::kOk);
      const ConstMatrixView q = view(pred.q);
      ASSERT_EQ(state.transform_block(0, 13, 13, view(pred.f), pred.x.data(), &q), Status::kOk);
      const Eigen::MatrixXd f = pred.f, qq = pred.q;
      ref.transform_block(0, 13, f, pred.x.data(), &qq);
      ASSERT_EQ(differing_entries(state, ref), 0) << "prediction, scene " << scene << " step " << step;

      std::vector<MeasurementBlock> blocks;
      const int nb = 1 + static_cast<int>(rng() % 20);
      for (int bi = 0; bi < nb; ++bi) {
        MeasurementBlock b;
        const int d = 1 + static_cast<int>(rng() % 7);
        b.reset(MeasurementKind::kXyzPoint, 0, d, std::min(d, 6));
        const int segs = 1 + static_cast<int>(rng() % 3);
        std::vector<int> used;
        for (int s = 0; s < segs; ++s) {
          int l = 0;
          do {
            l = pick(rng);
          } while (std::find(used.begin(), used.end(), l) != used.end());
          used.push_back(l);
          // The camera segment (offset 0, width 7..12) or a landmark.
          const bool camera = s == 0 && (rng() % 2) != 0;
          ASSERT_GE(camera ? b.add_segment(0, 7 + static_cast<int>(rng() % 6)) : b.add_segment(13 + w * l, w), 0);
        }
        for (int i = 0; i < d; ++i) {
          for (int k = 0; k < b.total_width(); ++k) b.h(i, k) = nd(rng) * 0.3;
          b.residual[i] = nd(rng) * 0.05;
        }
        const Eigen::MatrixXd rr = Eigen::MatrixXd::Random(d, d);
        b.r.topLeftCorner(d, d) = 0.01 * rr * rr.transpose() + 0.05 * Eigen::MatrixXd::Identity(d, d);
        b.s_regularization = (rng() % 2) != 0 ? 1e-9 : 0.0;
        blocks.push_back(b);
      }
      UpdateResult res;
      ASSERT_EQ(batched_update(state, blocks, quats, cfg, res), Status::kOk);
      ASSERT_EQ(res.accepted, nb);
      ASSERT_TRUE(ref.update(blocks, quats));
      rows_total += res.rows;
      ASSERT_EQ(differing_entries(state, ref), 0) << "update, scene " << scene << " step " << step << ", m = " << res.rows;

      if (step % 5 == 2) {  // a landmark block transform (the ID → XYZ and rigid-body paths use it)
        const int off = 13 + w * pick(rng);
        const Eigen::MatrixXd j = Eigen::MatrixXd::Identity(w, w) + 0.1 * Eigen::MatrixXd::Random(w, w);
        const Eigen::VectorXd xn = Eigen::Map<const Eigen::VectorXd>(state.mean_data() + off, w);
        ASSERT_EQ(state.transform_block(off, w, w, view(j), xn.data(), nullptr), Status::kOk);
        ref.transform_block(off, w, j, xn.data(), nullptr);
        ASSERT_EQ(differing_entries(state, ref), 0) << "block transform, scene " << scene << " step " << step;
      }
      ++steps;
    }
  }
  EXPECT_EQ(steps, 150);
  EXPECT_GT(rows_total, 150 * 20);  // blocks of 1–7 rows, many stacked updates wider than the 32-row chunks
}

// The prediction transform skips J's zero entries (update_kernels.cpp): against the dense loops on random P with
// rover-sized J (16 wide) of random sparsity: whole zero rows, identity rows, negative and denormal entries, and
// rows of every remainder of the 4-row vector loop, so every output still equals the dense sum bit for bit.
TEST(UpdateKernels, ThePredictionTransformSkippingJsZerosIsBitIdenticalToTheDenseLoops) {
  int transforms = 0, zeros = 0, entries = 0;
  for (int scene = 0; scene < 8; ++scene) {
    std::mt19937 rng(700 + static_cast<unsigned>(scene));
    std::normal_distribution<double> nd;
    const int w = scene < 4 ? 16 : 13;
    const int n = w + 3 * (20 + 7 * scene) + scene % 4;  // every remainder of the 4-row loop
    EkfState state;
    ASSERT_EQ(state.init(n), Status::kOk);
    Eigen::VectorXd x0(n);
    for (int i = 0; i < n; ++i) x0[i] = nd(rng);
    const Eigen::MatrixXd a = Eigen::MatrixXd::Random(n, n);
    const Eigen::MatrixXd p0 = 1e-3 * a * a.transpose() + 1e-2 * Eigen::MatrixXd::Identity(n, n);
    ASSERT_EQ(state.reset(x0.data(), view(p0)), Status::kOk);
    Reference ref;
    ref.load(state);
    for (int step = 0; step < 10; ++step) {
      Eigen::MatrixXd j = Eigen::MatrixXd::Zero(w, w);
      const double density = 0.1 + 0.1 * (step % 9);
      for (int i = 0; i < w; ++i) {
        const int kind = static_cast<int>(rng() % 6);
        for (int k = 0; k < w; ++k) {
          if (kind == 0) continue;                               // a zero row
          if (kind == 1) j(i, k) = i == k ? 1.0 : 0.0;          // an identity row
          else if (std::uniform_real_distribution<double>(0, 1)(rng) < density) j(i, k) = nd(rng);
          if (kind == 2 && k == 0) j(i, k) = -1e-310;            // a denormal term
        }
      }
      for (int i = 0; i < w; ++i) {
        for (int k = 0; k < w; ++k) zeros += j(i, k) == 0.0;
      }
      entries += w * w;
      const Eigen::MatrixXd qm = 1e-4 * Eigen::MatrixXd::Identity(w, w);
      const Eigen::VectorXd xn = Eigen::VectorXd::Random(w);
      const ConstMatrixView q = view(qm);
      ASSERT_EQ(state.transform_block(0, w, w, view(j), xn.data(), &q), Status::kOk);
      ref.transform_block(0, w, j, xn.data(), &qm);
      ASSERT_EQ(differing_entries(state, ref), 0) << "scene " << scene << " step " << step;
      ++transforms;
    }
  }
  EXPECT_EQ(transforms, 80);
  EXPECT_GT(zeros, entries / 3);  // the skipping is exercised
  EXPECT_LT(zeros, entries);
}

}  // namespace
}  // namespace cairn::estimation
