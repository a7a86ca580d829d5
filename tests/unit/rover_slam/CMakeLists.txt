# RoverSlam (fsw/estimation rover_slam.hpp): the rover's frame pipeline on a feature-level synthetic Mars yard
# (synthetic_world.hpp). The accuracy, NEES and long zero-heap runs take about a minute: label heavy.
cairn_add_test(rover_slam_basic_test SOURCES test_rover_slam_basic.cpp DEPS cairn_estimation cairn_vision)
cairn_add_test(rover_slam_test SOURCES test_rover_slam.cpp DEPS cairn_estimation cairn_vision ALLOC_GUARD
  LABELS unit heavy)
