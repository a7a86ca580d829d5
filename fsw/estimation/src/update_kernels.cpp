// Vectorised per-update loops (see update_kernels.hpp for why, and for the bit-identity rule they keep).
#include "update_kernels.hpp"

#include <cmath>
#include <cstring>

#include "cairn/estimation/state_layout.hpp"

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__)
#define CAIRN_KERNEL_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define CAIRN_KERNEL_CLONES
#endif
#define CAIRN_INLINE __attribute__((always_inline)) inline

namespace cairn::estimation::kernels {
namespace {

using v4d = double __attribute__((vector_size(32)));

CAIRN_INLINE v4d load_u(const double* p) noexcept {
  v4d v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}
CAIRN_INLINE void store_u(double* p, v4d v) noexcept { std::memcpy(p, &v, sizeof(v)); }
CAIRN_INLINE v4d bcast(double x) noexcept { return v4d{x, x, x, x}; }

constexpr int kMaxRows = 7;  // MeasurementBlock::kMaxDim
constexpr int kMaxWidth = 32;  // MeasurementBlock::kMaxColumns

template <int D, bool kAssign>
CAIRN_INLINE void p_ht_below_d(const double* p, std::size_t ld, int off, int w, int r0, int n, const double* h,
                               int h_ld, double* out, std::size_t out_ld) noexcept {
  int r = r0;
  for (; r + 4 <= n; r += 4) {
    v4d acc[D];
    for (int i = 0; i < D; ++i) acc[i] = v4d{0, 0, 0, 0};
    for (int k = 0; k < w; ++k) {
      const v4d pk = load_u(p + static_cast<std::size_t>(off + k) * ld + static_cast<std::size_t>(r));
      for (int i = 0; i < D; ++i) acc[i] += pk * bcast(h[i + k * h_ld]);
    }
    for (int i = 0; i < D; ++i) {
      double* o = out + static_cast<std::size_t>(r) + static_cast<std::size_t>(i) * out_ld;
      store_u(o, (kAssign ? v4d{0, 0, 0, 0} : load_u(o)) + acc[i]);
    }
  }
  for (; r < n; ++r) {
    for (int i = 0; i < D; ++i) {
      double s = 0.0;
      for (int k = 0; k < w; ++k) s += p[static_cast<std::size_t>(off + k) * ld + static_cast<std::size_t>(r)] * h[i + k * h_ld];
      double& o = out[static_cast<std::size_t>(r) + static_cast<std::size_t>(i) * out_ld];
      o = (kAssign ? 0.0 : o) + s;
    }
  }
}

}  // namespace

CAIRN_KERNEL_CLONES
void p_ht_below(const double* p, int ld, int off, int w, int r0, int n, const double* h, int h_ld, int d, double* out,
                int out_ld, bool assign) noexcept {
  const auto l = static_cast<std::size_t>(ld);
  const auto o = static_cast<std::size_t>(out_ld);
#define CAIRN_P_HT_CASE(D)                                                                   \
  case D:                                                                                    \
    if (assign) {                                                                            \
      p_ht_below_d<D, true>(p, l, off, w, r0, n, h, h_ld, out, o);                           \
    } else {                                                                                 \
      p_ht_below_d<D, false>(p, l, off, w, r0, n, h, h_ld, out, o);                          \
    }                                                                                        \
    break;
  switch (d) {
    CAIRN_P_HT_CASE(1)
    CAIRN_P_HT_CASE(2)
    CAIRN_P_HT_CASE(3)
    CAIRN_P_HT_CASE(4)
    CAIRN_P_HT_CASE(5)
    CAIRN_P_HT_CASE(6)
    CAIRN_P_HT_CASE(7)
    default: break;
  }
#undef CAIRN_P_HT_CASE
}

CAIRN_KERNEL_CLONES
void p_ht_above(const double* p, int ld, int off, int w, const double* h, int h_ld, int d, double* out, int out_ld,
                bool assign) noexcept {
  if (d <= 0 || d > kMaxRows || w <= 0 || w > kMaxWidth) return;
  // H's columns padded to 8 rows, so that each k is two whole vectors over i.
  double hp[kMaxWidth * 8];
  for (int k = 0; k < w; ++k) {
    for (int i = 0; i < 8; ++i) hp[k * 8 + i] = i < d ? h[i + k * h_ld] : 0.0;
  }
  const auto o = static_cast<std::size_t>(out_ld);
  double s[8];
  for (int r = 0; r < off; ++r) {
    const double* pv = p + static_cast<std::size_t>(r) * static_cast<std::size_t>(ld) + static_cast<std::size_t>(off);
    v4d a0 = v4d{0, 0, 0, 0};
    v4d a1 = v4d{0, 0, 0, 0};
    if (d > 4) {
      for (int k = 0; k < w; ++k) {
        const v4d b = bcast(pv[k]);
        a0 += b * load_u(hp + k * 8);
        a1 += b * load_u(hp + k * 8 + 4);
      }
    } else {
      for (int k = 0; k < w; ++k) a0 += bcast(pv[k]) * load_u(hp + k * 8);
    }
    std::memcpy(s, &a0, sizeof(a0));
    std::memcpy(s + 4, &a1, sizeof(a1));
    for (int i = 0; i < d; ++i) {
      double& y = out[static_cast<std::size_t>(r) + static_cast<std::size_t>(i) * o];
      y = (assign ? 0.0 : y) + s[i];
    }
  }
}

CAIRN_KERNEL_CLONES
void right_solve_lower_transpose(double* x, int n, int m, const double* l, int ldl) noexcept {
  if (n <= 0 || m <= 0 || m > kMaxMeasurementRows) return;
  const auto ln = static_cast<std::size_t>(n);
  const auto ll = static_cast<std::size_t>(ldl);
  double inv[kMaxMeasurementRows];
  for (int k = 0; k < m; ++k) inv[k] = 1.0 / l[static_cast<std::size_t>(k) * ll + static_cast<std::size_t>(k)];
  // Thirty-two rows at a time through every column: the rows' finished columns stay in L1 while later columns
  // read them, and eight independent accumulators hide the latency of the serial j chain of each element.
  int r = 0;
  for (; r + 32 <= n; r += 32) {
    double* xr = x + r;
    for (int k = 0; k < m; ++k) {
      double* xk = xr + static_cast<std::size_t>(k) * ln;
      v4d a[8];
      for (int q = 0; q < 8; ++q) a[q] = load_u(xk + 4 * q);
      const double* lk = l + k;
      for (int j = 0; j < k; ++j) {
        const double* xj = xr + static_cast<std::size_t>(j) * ln;
        const v4d c = bcast(lk[static_cast<std::size_t>(j) * ll]);
        for (int q = 0; q < 8; ++q) a[q] -= load_u(xj + 4 * q) * c;
      }
      const v4d s = bcast(inv[k]);
      for (int q = 0; q < 8; ++q) store_u(xk + 4 * q, a[q] * s);
    }
  }
  for (; r + 4 <= n; r += 4) {
    double* xr = x + r;
    for (int k = 0; k < m; ++k) {
      double* xk = xr + static_cast<std::size_t>(k) * ln;
      v4d a0 = load_u(xk);
      const double* lk = l + k;
      for (int j = 0; j < k; ++j) a0 -= load_u(xr + static_cast<std::size_t>(j) * ln) * bcast(lk[static_cast<std::size_t>(j) * ll]);
      store_u(xk, a0 * bcast(inv[k]));
    }
  }
  for (; r < n; ++r) {
    for (int k = 0; k < m; ++k) {
      double v = x[static_cast<std::size_t>(k) * ln + static_cast<std::size_t>(r)];
      for (int j = 0; j < k; ++j) {
        v -= x[static_cast<std::size_t>(j) * ln + static_cast<std::size_t>(r)] * l[static_cast<std::size_t>(j) * ll + static_cast<std::size_t>(k)];
      }
      x[static_cast<std::size_t>(k) * ln + static_cast<std::size_t>(r)] = v * inv[k];
    }
  }
}

CAIRN_KERNEL_CLONES
void add_h_pht(const double* h, int h_ld, int d, int w, const double* pht_seg, int n, int m, double* s_rows,
               int lds) noexcept {
  if (d <= 0 || d > kMaxRows || w <= 0 || w > kMaxWidth) return;
  double hp[kMaxWidth * 8];
  for (int k = 0; k < w; ++k) {
    for (int i = 0; i < 8; ++i) hp[k * 8 + i] = i < d ? h[i + k * h_ld] : 0.0;
  }
  double v[8];
  for (int j = 0; j < m; ++j) {
    const double* pcol = pht_seg + static_cast<std::size_t>(j) * static_cast<std::size_t>(n);
    v4d a0 = v4d{0, 0, 0, 0};
    v4d a1 = v4d{0, 0, 0, 0};
    for (int k = 0; k < w; ++k) {
      const v4d c = bcast(pcol[k]);
      a0 += load_u(hp + k * 8) * c;
      a1 += load_u(hp + k * 8 + 4) * c;
    }
    std::memcpy(v, &a0, sizeof(a0));
    std::memcpy(v + 4, &a1, sizeof(a1));
    double* sj = s_rows + static_cast<std::size_t>(j) * static_cast<std::size_t>(lds);
    for (int i = 0; i < d; ++i) sj[i] += v[i];
  }
}

CAIRN_KERNEL_CLONES
void mean_and_diagonal(double* x, double* diag, const double* xm, int n, int m, const double* v) noexcept {
  const auto ln = static_cast<std::size_t>(n);
  int r = 0;
  for (; r + 16 <= n; r += 16) {
    v4d ax[4], ad[4];
    for (int q = 0; q < 4; ++q) {
      ax[q] = load_u(x + r + 4 * q);
      ad[q] = load_u(diag + r + 4 * q);
    }
    for (int k = 0; k < m; ++k) {
      const double* xk = xm + static_cast<std::size_t>(k) * ln + static_cast<std::size_t>(r);
      const v4d vk = bcast(v[k]);
      for (int q = 0; q < 4; ++q) {
        const v4d e = load_u(xk + 4 * q);
        ax[q] += e * vk;
        ad[q] -= e * e;
      }
    }
    for (int q = 0; q < 4; ++q) {
      store_u(x + r + 4 * q, ax[q]);
      store_u(diag + r + 4 * q, ad[q]);
    }
  }
  for (; r < n; ++r) {
    double a = x[r], d = diag[r];
    for (int k = 0; k < m; ++k) {
      const double e = xm[static_cast<std::size_t>(k) * ln + static_cast<std::size_t>(r)];
      a += e * v[k];
      d -= e * e;
    }
    x[r] = a;
    diag[r] = d;
  }
}

CAIRN_KERNEL_CLONES
bool cholesky_lower(double* a, int m, int ld) noexcept {
  const auto l = static_cast<std::size_t>(ld);
  for (int j = 0; j < m; ++j) {
    double* cj = a + static_cast<std::size_t>(j) * l;
    double d = cj[j];
    for (int k = 0; k < j; ++k) {
      const double v = a[static_cast<std::size_t>(j) + static_cast<std::size_t>(k) * l];
      d -= v * v;
    }
    if (!(d > 0.0) || !std::isfinite(d)) return false;
    const double ljj = std::sqrt(d);
    cj[j] = ljj;
    const v4d lj = bcast(ljj);
    int i = j + 1;
    // Four row vectors at once: independent accumulators over the serial k chain.
    for (; i + 16 <= m; i += 16) {
      v4d v[4];
      for (int q = 0; q < 4; ++q) v[q] = load_u(cj + i + 4 * q);
      for (int k = 0; k < j; ++k) {
        const double* ak = a + static_cast<std::size_t>(i) + static_cast<std::size_t>(k) * l;
        const v4d c = bcast(a[static_cast<std::size_t>(j) + static_cast<std::size_t>(k) * l]);
        for (int q = 0; q < 4; ++q) v[q] -= load_u(ak + 4 * q) * c;
      }
      for (int q = 0; q < 4; ++q) store_u(cj + i + 4 * q, v[q] / lj);
    }
    for (; i + 4 <= m; i += 4) {
      v4d v = load_u(cj + i);
      for (int k = 0; k < j; ++k) {
        v -= load_u(a + static_cast<std::size_t>(i) + static_cast<std::size_t>(k) * l) *
             bcast(a[static_cast<std::size_t>(j) + static_cast<std::size_t>(k) * l]);
      }
      store_u(cj + i, v / lj);
    }
    for (; i < m; ++i) {
      double v = cj[i];
      for (int k = 0; k < j; ++k) {
        v -= a[static_cast<std::size_t>(i) + static_cast<std::size_t>(k) * l] * a[static_cast<std::size_t>(j) + static_cast<std::size_t>(k) * l];
      }
      cj[i] = v / ljj;
    }
  }
  return true;
}

CAIRN_KERNEL_CLONES
void transform_rows_below(double* p, int ld, int off, int w_old, int w_new, int r0, int n, const double* jt) noexcept {
  if (w_old <= 0 || w_old > kMaxRobotDim || w_new <= 0 || w_new > w_old) return;
  const auto l = static_cast<std::size_t>(ld);
  double* base = p + static_cast<std::size_t>(off) * l;
  // Only J's nonzero entries: a motion model's F is mostly zeros (the rover's 16×16 has about a third nonzero). On
  // finite P a skipped term is ±0 added to a sum that starts at +0, which leaves every sum's bits as they were.
  int nz[kMaxRobotDim][kMaxRobotDim];
  int nz_count[kMaxRobotDim];
  for (int i = 0; i < w_new; ++i) {
    nz_count[i] = 0;
    for (int k = 0; k < w_old; ++k) {
      if (jt[i * w_old + k] != 0.0) nz[i][nz_count[i]++] = k;
    }
  }
  int r = r0;
  v4d v[kMaxRobotDim];
  for (; r + 4 <= n; r += 4) {
    for (int k = 0; k < w_old; ++k) v[k] = load_u(base + static_cast<std::size_t>(k) * l + static_cast<std::size_t>(r));
    for (int i = 0; i < w_new; ++i) {
      v4d s = v4d{0, 0, 0, 0};
      const double* ji = jt + i * w_old;
      for (int q = 0; q < nz_count[i]; ++q) s += bcast(ji[nz[i][q]]) * v[nz[i][q]];
      store_u(base + static_cast<std::size_t>(i) * l + static_cast<std::size_t>(r), s);
    }
  }
  double vs[kMaxRobotDim];
  for (; r < n; ++r) {
    for (int k = 0; k < w_old; ++k) vs[k] = base[static_cast<std::size_t>(k) * l + static_cast<std::size_t>(r)];
    for (int i = 0; i < w_new; ++i) {
      double s = 0.0;
      const double* ji = jt + i * w_old;
      for (int q = 0; q < nz_count[i]; ++q) s += ji[nz[i][q]] * vs[nz[i][q]];
      base[static_cast<std::size_t>(i) * l + static_cast<std::size_t>(r)] = s;
    }
  }
}

CAIRN_KERNEL_CLONES
void combine_four_columns(double* c0, double* c1, double* c2, double* c3, int r0, int n, const double* jb) noexcept {
  int i = r0;
  const v4d j0 = bcast(jb[0]), j1 = bcast(jb[1]), j2 = bcast(jb[2]), j3 = bcast(jb[3]);
  const v4d j4 = bcast(jb[4]), j5 = bcast(jb[5]), j6 = bcast(jb[6]), j7 = bcast(jb[7]);
  const v4d j8 = bcast(jb[8]), j9 = bcast(jb[9]), j10 = bcast(jb[10]), j11 = bcast(jb[11]);
  const v4d j12 = bcast(jb[12]), j13 = bcast(jb[13]), j14 = bcast(jb[14]), j15 = bcast(jb[15]);
  for (; i + 4 <= n; i += 4) {
    const v4d v0 = load_u(c0 + i), v1 = load_u(c1 + i), v2 = load_u(c2 + i), v3 = load_u(c3 + i);
    store_u(c0 + i, v0 * j0 + v1 * j4 + v2 * j8 + v3 * j12);
    store_u(c1 + i, v0 * j1 + v1 * j5 + v2 * j9 + v3 * j13);
    store_u(c2 + i, v0 * j2 + v1 * j6 + v2 * j10 + v3 * j14);
    store_u(c3 + i, v0 * j3 + v1 * j7 + v2 * j11 + v3 * j15);
  }
  for (; i < n; ++i) {
    const double v0 = c0[i], v1 = c1[i], v2 = c2[i], v3 = c3[i];
    c0[i] = v0 * jb[0] + v1 * jb[4] + v2 * jb[8] + v3 * jb[12];
    c1[i] = v0 * jb[1] + v1 * jb[5] + v2 * jb[9] + v3 * jb[13];
    c2[i] = v0 * jb[2] + v1 * jb[6] + v2 * jb[10] + v3 * jb[14];
    c3[i] = v0 * jb[3] + v1 * jb[7] + v2 * jb[11] + v3 * jb[15];
  }
}

CAIRN_KERNEL_CLONES
void row_transforms(double* col, const int* offsets, int b0, int nb, const double* j_all) noexcept {
  for (int b = b0; b < nb; ++b) {
    const double* jb = j_all + 16 * b;
    double* p4 = col + offsets[b];
    const v4d v0 = bcast(p4[0]), v1 = bcast(p4[1]), v2 = bcast(p4[2]), v3 = bcast(p4[3]);
    store_u(p4, load_u(jb) * v0 + load_u(jb + 4) * v1 + load_u(jb + 8) * v2 + load_u(jb + 12) * v3);
  }
}

}  // namespace cairn::estimation::kernels
