# cairn-bench-ekf: predict+update time against the state size, the covariance-update GFLOP/s beside a same-run
# dgemm, the rigid-body / point time ratio of the paper's construction (Fig. 7, Eq. 50) and the n = 3013, m = 60
# update time.
cairn_add_bench(ekf SOURCES bench_ekf.cpp DEPS cairn_estimation cairn_bench_filter)
