# Golden outputs (expected/*.csv, committed): a synthetic camera + CAN drive through cairn-fsw and MRCLAM Robot 1
# through the range-bearing SLAM; any change of results fails. `toolchain/run golden` rewrites expected/.
if(NOT TARGET cairn-fsw OR NOT TARGET cairn_mrclam OR NOT TARGET cairn_test_recording OR CMAKE_CROSSCOMPILING_EMULATOR)
  message(STATUS "golden outputs test: needs cairn-fsw, the tools and a host build")
  return()
endif()
cairn_add_test(golden_outputs_test SOURCES golden_outputs_test.cpp
  DEPS cairn_test_recording cairn_test_support cairn_mrclam LABELS integration)
add_dependencies(golden_outputs_test cairn-fsw)
target_compile_definitions(golden_outputs_test PRIVATE CAIRN_FSW_EXE="$<TARGET_FILE:cairn-fsw>")
target_include_directories(golden_outputs_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/integration/fsw)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # GCC 12 at -O1 with the sanitizers: the known std::regex "may be used uninitialized" false positive.
  target_compile_options(golden_outputs_test PRIVATE -Wno-maybe-uninitialized)
endif()
