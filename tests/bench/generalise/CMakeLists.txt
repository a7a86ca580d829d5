# cairn-bench-generalise: rendered drives beyond the demo's (speed, terrain, lens, wheel slip) through cairn-fsw's
# fast replay, each scored against its ground truth and its own dead reckoning (README.md).
if(NOT TARGET cairn-fsw OR NOT TARGET cairn-sim OR NOT TARGET cairn-ground)
  message(STATUS "tests/bench/generalise: needs cairn-fsw, cairn-sim and cairn-ground (host build)")
  return()
endif()
cairn_add_bench(generalise SOURCES generalise_bench.cpp DEPS cairn_eval)
if(TARGET cairn-bench-generalise)
  # It runs these three as child processes: `toolchain/run bench generalise` builds only the bench target.
  add_dependencies(cairn-bench-generalise cairn-fsw cairn-sim cairn-ground)
endif()
