# Test-side harness of RoverSlam on a recording (cairn-sim rover's build/sim/default): writes TUM poses for
# cairn-eval. A host tool, built with the tools (it needs yaml-cpp, the replay driver and the eval library).
if(NOT TARGET cairn_eval OR NOT TARGET cairn_replay OR NOT TARGET cairn_odometry_tracker OR NOT CAIRN_HAVE_YAML)
  return()
endif()
add_executable(rover_slam_replay rover_slam_replay.cpp)
target_link_libraries(rover_slam_replay PRIVATE cairn_flags cairn_source_dir cairn_slam cairn_integrity
  cairn_replay cairn_odometry cairn_odometry_tracker cairn_eval yaml-cpp)
set_target_properties(rover_slam_replay PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# cairn-convert + cairn-slam + cairn-eval on KITTI 07 and EuRoC V1_01 (../shared/data; skips without it).
if(TARGET cairn-slam AND TARGET cairn-convert)
  cairn_add_test(test_visual_slam_real SOURCES test_visual_slam_real.cpp DEPS cairn_eval LABELS integration)
  target_compile_definitions(test_visual_slam_real PRIVATE
    CAIRN_CONVERT="$<TARGET_FILE:cairn-convert>" CAIRN_SLAM="$<TARGET_FILE:cairn-slam>"
    CAIRN_EVAL="$<TARGET_FILE:cairn-eval>" CAIRN_TEST_WORK_DIR="${CMAKE_CURRENT_BINARY_DIR}/visual_slam_real")
  add_dependencies(test_visual_slam_real cairn-convert cairn-slam cairn-eval)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC 12 at -O1 with the sanitizers: the known std::regex "may be used uninitialized" false positive (as for
    # cairn_fsw_test in tests/integration/fsw).
    target_compile_options(test_visual_slam_real PRIVATE -Wno-maybe-uninitialized)
  endif()
endif()
