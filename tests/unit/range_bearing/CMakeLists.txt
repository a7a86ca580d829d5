# Range-bearing observation, planar unicycle/Ackermann models, correlated landmark initialisation (EST-40..44).
cairn_add_test(cairn_range_bearing_tests SOURCES test_range_bearing.cpp test_planar_motion.cpp test_planar_slam.cpp
  DEPS cairn_estimation)
cairn_add_test(cairn_range_bearing_zero_heap SOURCES test_planar_slam_zero_heap.cpp DEPS cairn_estimation ALLOC_GUARD
  LABELS unit heavy)
