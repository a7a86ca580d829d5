# fsw/integrity: the estimator integrity monitor (NIS window, covariance and state checks, reset policy), the
# plausibility gate of decoded odometry samples, and rate-limited event reporting. Runtime: no heap.
cairn_add_library(cairn_integrity FSW
  SOURCES src/integrity_monitor.cpp src/nis_window.cpp src/input_gate.cpp
  DEPS cairn_estimation cairn_odometry cairn_odometry_tracker cairn_core Eigen3::Eigen)
