# cairn-bench-soak: the flight software looping a recording in fast mode for a simulated duration (the
# soak): RSS over time, heap allocations after init, frame-time percentiles, estimator and integrity health.
if(NOT TARGET cairn-fsw)  # cairn_test_recording (tests/integration/fsw) exists exactly when cairn-fsw does
  return()
endif()
cairn_add_bench(soak SOURCES soak_bench.cpp DEPS cairn_flight cairn_replay cairn_udp cairn_test_recording cairn_alloc_guard)
if(TARGET cairn-bench-soak)  # not there without Google Benchmark (the cross builds)
  target_include_directories(cairn-bench-soak PRIVATE ${PROJECT_SOURCE_DIR}/tests/integration/fsw)
endif()
