// EKF benchmark (EST-17): see CMakeLists.txt. Timings are the minimum over repetitions (the host is shared),
// each figure printed next to its same-run reference.
#include <benchmark/benchmark.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include "cairn/bench/bench_report.hpp"
#include "cairn/bench/cpu_time.hpp"
#include "cairn/bench/synthetic_filter.hpp"
#include "cairn/estimation/constant_velocity_model.hpp"
#include "cairn/estimation/ekf_state.hpp"
#include "cairn/estimation/ekf_update.hpp"
#include "cairn/estimation/symmetric_rank_update.hpp"

namespace {

using namespace cairn;
using namespace cairn::estimation;

// The synthetic frame (tests/bench/support): the 13-state camera followed by landmarks of width w (3 = XYZ,
// 7 = rigid body), one frame's measurement blocks of `rows` rows each touching the camera pose and one landmark.
const bench::SyntheticFilterConfig kFilter{ConstantVelocityConfig{0.5, 0.5}, 1.0 / 30, 1e-2, 0.0};

double predict_update_ms(int n_landmarks, int w, int block_rows, int m, int reps) {
  const double ms = bench::predict_update_ms(kFilter, n_landmarks, w, block_rows, m, reps);
  if (ms < 0.0) std::abort();
  return ms;
}

struct KernelRates {
  double syrk_gflops;
  double gemm_gflops;
};

// The covariance rank-m update alone, against an Eigen dgemm of the same shape (n×m · m×n) in the same run.
KernelRates kernel_rates(int n, int m, int reps) {
  Eigen::MatrixXd c = Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd x = Eigen::MatrixXd::Random(n, m) * 1e-4;
  std::vector<double> pack(syrk_pack_size(n, m));
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(n, n);
  const double t_syrk = bench::min_thread_cpu_ms(reps, [&] {
    benchmark::DoNotOptimize(syrk_lower_subtract(c.data(), n, x.data(), n, n, m, pack.data()));
  });
  const double t_gemm = bench::min_thread_cpu_ms(reps, [&] {
    g.noalias() -= x * x.transpose();
    benchmark::DoNotOptimize(g.data());
  });
  // The lower-triangle update does n(n+1)/2 · m multiply-adds; the gemm 2 n² m flops.
  return {static_cast<double>(n) * (n + 1) * m / (t_syrk * 1e6), 2.0 * n * n * m / (t_gemm * 1e6)};
}

double square_dgemm_gflops(int n, int reps) {
  Eigen::MatrixXd a = Eigen::MatrixXd::Random(n, n), b = Eigen::MatrixXd::Random(n, n), c(n, n);
  const double t = bench::min_thread_cpu_ms(reps, [&] {
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
  });
  return 2.0 * n * n * static_cast<double>(n) / (t * 1e6);
}

void BM_PredictUpdate(benchmark::State& st) {
  bench::SyntheticFilter f(kFilter);
  if (!f.init(static_cast<int>(st.range(0)), 3, 2, 60)) std::abort();
  for (auto _ : st) {
    if (!f.predict_update()) std::abort();
  }
  st.counters["n"] = 13 + 3 * static_cast<double>(st.range(0));
}
BENCHMARK(BM_PredictUpdate)->Arg(29)->Arg(329)->Arg(1000)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  cairn::bench::BenchReport report("ekf", argc, argv);
  std::printf("covariance kernel variant: %s; times are the minimum thread-CPU time over repetitions\n",
              syrk_kernel_variant());

  // 1. predict + update time against n (XYZ points, m = 60 rows), with the kernel rate beside dgemm.
  std::printf("%8s %6s %14s %16s %16s %8s\n", "n", "m", "pred+upd ms", "cov upd GFLOP/s", "dgemm GFLOP/s", "ratio");
  double cov_gflops_big = 0.0, dgemm_big = 0.0;
  for (int n_points : {29, 66, 162, 329, 662}) {
    const int n = 13 + 3 * n_points;
    const int m = 60;
    const int reps = n < 1000 ? 20 : 5;  // n = 3013 follows below
    const double ms = predict_update_ms(n_points, 3, 2, m, reps);
    const KernelRates k = kernel_rates(n, m, reps);
    std::printf("%8d %6d %14.3f %16.2f %16.2f %8.2f\n", n, m, ms, k.syrk_gflops, k.gemm_gflops,
                k.syrk_gflops / k.gemm_gflops);
    report.row({{"n", n}, {"m", m}, {"predict_update_ms", ms}, {"cov_update_gflops", k.syrk_gflops},
                {"dgemm_gflops", k.gemm_gflops}});
    if (n >= 3000) {
      cov_gflops_big = k.syrk_gflops;
      dgemm_big = k.gemm_gflops;
    }
  }

  // 2. Full update with 60 rows at n = 3013 (30 XYZ observations of 2 rows), and the kernel at that size.
  const double ms3013 = predict_update_ms(1000, 3, 2, 60, 5);
  const KernelRates k3013 = kernel_rates(3013, 60, 3);
  cov_gflops_big = k3013.syrk_gflops;
  dgemm_big = k3013.gemm_gflops;
  std::printf("n = 3013, m = 60: predict+update %.2f ms (target < 33 ms); covariance update %.2f GFLOP/s vs same-run "
              "dgemm (3013x60 * 60x3013) %.2f GFLOP/s = %.0f%% (target >= 50%%)\n",
              ms3013, k3013.syrk_gflops, k3013.gemm_gflops, 100.0 * k3013.syrk_gflops / k3013.gemm_gflops);
  report.row({{"n", 3013}, {"m", 60}, {"predict_update_ms", ms3013}, {"cov_update_gflops", k3013.syrk_gflops},
              {"dgemm_gflops", k3013.gemm_gflops}});
  const double square = square_dgemm_gflops(1000, 3);
  std::printf("reference square dgemm 1000x1000: %.2f GFLOP/s\n", square);

  // 3. Rigid bodies vs points (paper Sec. 3.6, Fig. 7): D bodies of 10 points (13 + 7D) against 10·D XYZ points
  //    (13 + 30D), the same 56 measurement rows (8 virtual observations of 7 rows / 28 points of 2 rows).
  std::printf("%6s %10s %10s %12s %12s %8s %8s\n", "D", "n_rigid", "n_point", "rigid ms", "point ms", "ratio", "theory");
  double ratio_big = 0.0;
  int d_big = 0;
  // Up to the state ceiling: the point-only filter of D = 136 has n = 13 + 30·136 = 4093 ≤ 4096.
  for (int d : {10, 25, 50, 64, 100, 136}) {
    if (13 + 30 * d > kStateCeiling) continue;
    const int reps = d < 50 ? 10 : 5;
    const double t_rigid = predict_update_ms(d, 7, 7, 56, reps);
    const double t_point = predict_update_ms(10 * d, 3, 2, 56, reps);
    const double theory = std::pow((13.0 + 7 * d) / (13.0 + 30 * d), 2.0);
    std::printf("%6d %10d %10d %12.3f %12.3f %8.4f %8.4f\n", d, 13 + 7 * d, 13 + 30 * d, t_rigid, t_point,
                t_rigid / t_point, theory);
    report.row({{"bodies", d}, {"n_rigid", 13 + 7 * d}, {"n_point", 13 + 30 * d}, {"rigid_ms", t_rigid},
                {"point_ms", t_point}, {"ratio", t_rigid / t_point}, {"theory_ratio", theory}});
    ratio_big = t_rigid / t_point;
    d_big = d;
  }
  std::printf("rigid/point time ratio at D = %d: %.4f (target <= 0.06; Eq. 50 limit 49/900 = 0.0544)\n", d_big,
              ratio_big);

  report.metric("rigid_point_ratio", ratio_big);
  report.metric("rigid_point_ratio_bodies", d_big);
  report.metric("cov_update_gflops", cov_gflops_big);
  report.metric("dgemm_gflops", dgemm_big);
  report.metric("dgemm_square_1000_gflops", square);
  report.metric("update_ms_n3013_m60", ms3013);

  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return report.write() ? 0 : 1;
}
