# Test-side harness of RoverSlam on a recording (cairn-sim rover's build/sim/default): writes TUM poses for
# cairn-eval. A host tool, built with the tools (it needs yaml-cpp, the replay driver and the eval library).
if(NOT TARGET cairn_eval OR NOT TARGET cairn_replay OR NOT TARGET cairn_odometry_tracker OR NOT CAIRN_HAVE_YAML)
  return()
endif()
add_executable(rover_slam_replay rover_slam_replay.cpp)
target_link_libraries(rover_slam_replay PRIVATE cairn_flags cairn_source_dir cairn_estimation cairn_vision
  cairn_replay cairn_odometry cairn_odometry_tracker cairn_eval yaml-cpp)
set_target_properties(rover_slam_replay PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
