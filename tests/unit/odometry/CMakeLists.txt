cairn_add_test(test_odometry
  SOURCES test_dbc_parse.cpp test_dbc_quirks.cpp test_dbc_codec.cpp test_frame_validator.cpp test_rover_samples.cpp
  DEPS cairn_odometry ALLOC_GUARD)
cairn_add_test(test_odometry_tracker SOURCES test_odometry_tracker.cpp DEPS cairn_odometry_tracker ALLOC_GUARD)
