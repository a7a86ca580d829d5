# libFuzzer targets. Built only in the `fuzz` preset (clang-14), which compiles the whole tree
# with -fsanitize=fuzzer-no-link,address,undefined through CMAKE_CXX_FLAGS; the executables here add the
# libFuzzer main. Each target's body lives in <name>/<name>_target.hpp so that tests/unit/fuzz_corpus replays
# the seed corpus (tests/fuzz/corpus/<name>/) through the same code in every normal build.
# Run them with toolchain/fuzz.sh [seconds].
option(CAIRN_FUZZ "Build the libFuzzer targets (needs clang; use the fuzz preset)" OFF)

# The per-target headers, for the libFuzzer mains and for the corpus regression test.
add_library(cairn_fuzz_targets INTERFACE)
target_include_directories(cairn_fuzz_targets INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})

if(NOT CAIRN_FUZZ)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CAIRN_FUZZ needs clang (libFuzzer); configure with the fuzz preset")
endif()

set(CAIRN_FUZZ_TARGETS "" CACHE INTERNAL "")
# cairn_add_fuzzer(NAME DEPS ...): executable cairn-fuzz-NAME from NAME/NAME_fuzzer.cpp.
function(cairn_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(cairn-fuzz-${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}/${name}_fuzzer.cpp)
  target_link_libraries(cairn-fuzz-${name} PRIVATE cairn_flags cairn_fuzz_targets ${ARG_DEPS})
  target_compile_options(cairn-fuzz-${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(cairn-fuzz-${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  set(CAIRN_FUZZ_TARGETS ${CAIRN_FUZZ_TARGETS} cairn-fuzz-${name} CACHE INTERNAL "")
endfunction()

cairn_add_fuzzer(candump DEPS cairn_candump)
cairn_add_fuzzer(dbc DEPS cairn_odometry)
cairn_add_fuzzer(telemetry DEPS cairn_telemetry)
cairn_add_fuzzer(pgm DEPS cairn_replay)
cairn_add_fuzzer(v4l2_convert DEPS cairn_camera_pool)
cairn_add_fuzzer(v4l2_dequeue DEPS cairn_v4l2)
if(CAIRN_HAVE_YAML)
  cairn_add_fuzzer(config DEPS cairn_app_config)
endif()
add_custom_target(cairn-fuzz-all DEPENDS ${CAIRN_FUZZ_TARGETS})
