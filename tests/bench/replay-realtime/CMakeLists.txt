# cairn-bench-replay-realtime: cairn-fsw in real-time replay at the default schedule (per-task times against their
# budgets, overruns, slips, wake latency) and the same recording's fast-mode wall time (README.md).
# cairn_test_recording (tests/integration/fsw, configured after this folder) exists whenever cairn-fsw does.
if(NOT TARGET cairn-fsw OR NOT TARGET cairn-ground)
  message(STATUS "tests/bench/replay-realtime: needs cairn-fsw and cairn-ground (host build)")
  return()
endif()
cairn_add_bench(replay-realtime SOURCES replay_realtime.cpp
  DEPS cairn_flight cairn_replay cairn_udp cairn_test_recording)
if(TARGET cairn-bench-replay-realtime)
  target_include_directories(cairn-bench-replay-realtime PRIVATE ${PROJECT_SOURCE_DIR}/tests/integration/fsw)
  # It runs these two as child processes: `toolchain/run bench replay-realtime` builds only the bench target.
  add_dependencies(cairn-bench-replay-realtime cairn-fsw cairn-ground)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # The std::regex false positive of GCC 12 at -O1 with the sanitizers (see tests/integration/fsw).
    target_compile_options(cairn-bench-replay-realtime PRIVATE -Wno-maybe-uninitialized)
  endif()
endif()
