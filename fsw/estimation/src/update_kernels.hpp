#pragma once
// Private O(n·w) and O(n·m²) loops of the EKF update and the state transforms (ekf_update.cpp, ekf_state.cpp).
//
// Why they are separate: next to the n²·m rank update these loops are the fixed per-update cost, and in a small
// filter (rigid bodies: n ≈ 460 at 640 features) they were half of the predict + update time (Fig. 7). Each is
// vectorised across the index whose elements are independent (rows of P, rows of X, rows of a Cholesky column)
// and, like the rank update, compiled twice on x86-64 (default and AVX2, chosen at load time). Every output
// element is computed with exactly the operations, in exactly the order, of the scalar loops they replace
// (same k order, same starting value, no contraction under -ffp-contract=off), so results are bit-identical to
// the previous code and between the clones.
#include <cstddef>

namespace cairn::estimation::kernels {

// out(r, i) += Σ_k P(r, off + k) · h(i, k) for rows r in [r0, n) below the segment, i < d ≤ 7, k < w.
// p is the lower-triangle covariance with leading dimension ld (rows r ≥ off + w read column off + k).
// With `assign`, out(r, i) = +0.0 + Σ (what += gives on a cleared output) without reading it.
void p_ht_below(const double* p, int ld, int off, int w, int r0, int n, const double* h, int h_ld, int d, double* out,
                int out_ld, bool assign) noexcept;

// The same for rows r < off above the segment, where P(r, off + k) is read from its mirror P(off + k, r)
// (w contiguous entries of column r).
void p_ht_above(const double* p, int ld, int off, int w, const double* h, int h_ld, int d, double* out, int out_ld,
                bool assign) noexcept;

// X ← X L⁻ᵀ in place: X is n×m (leading dimension n), L the m×m lower Cholesky factor (leading dimension ldl).
void right_solve_lower_transpose(double* x, int n, int m, const double* l, int ldl) noexcept;

// S(row0 + i, j) += Σ_k h(i, k) · PHᵀ(seg + k, j) for j < m, i < d ≤ 7, k < w: one block segment's share of
// S = H (P Hᵀ). h points at the segment's first column (leading dimension h_ld), pht_seg at PHᵀ(seg, 0) (leading
// dimension n), s_rows at S(row0, 0) (leading dimension lds).
void add_h_pht(const double* h, int h_ld, int d, int w, const double* pht_seg, int n, int m, double* s_rows,
               int lds) noexcept;

// x(r) += Σ_k X(r, k) v(k) and diag(r) −= Σ_k X(r, k)², k ascending, for r < n: the mean update and the
// diagonal of P − X Xᵀ in one pass over X (n×m, leading dimension n).
void mean_and_diagonal(double* x, double* diag, const double* xm, int n, int m, const double* v) noexcept;

// In-place Cholesky of the leading m×m of a column-major buffer (lower triangle). False if not PD.
[[nodiscard]] bool cholesky_lower(double* a, int m, int ld) noexcept;

// Rows r in [r0, n) of the block columns [off, off + w_old): P(r, off + i) ← Σ_k J(i, k) P(r, off + k) for
// i < w_new. jt is J row-major (jt[i·w_old + k]).
void transform_rows_below(double* p, int ld, int off, int w_old, int w_new, int r0, int n, const double* jt) noexcept;

// Columns c0..c3 (rows [r0, n)) ← [c0 c1 c2 c3] J_bᵀ with J_b column-major 4×4.
void combine_four_columns(double* c0, double* c1, double* c2, double* c3, int r0, int n, const double* jb) noexcept;

// For every b in [b0, nb): col[offsets[b]..+4) ← J_b col[offsets[b]..+4), J_b = j_all + 16 b (column-major).
void row_transforms(double* col, const int* offsets, int b0, int nb, const double* j_all) noexcept;

}  // namespace cairn::estimation::kernels
