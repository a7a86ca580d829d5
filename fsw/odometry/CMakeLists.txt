# cairn_odometry: DBC decode tables, signal decoding/encoding, the rover frame validator and rover samples.
cairn_add_library(cairn_odometry FSW
  SOURCES src/dbc_line_cursor.cpp src/dbc_parse.cpp src/dbc_tables_finish.cpp src/dbc_codec.cpp src/frame_validator.cpp src/rover_samples.cpp
  DEPS cairn_core cairn_hal)
target_compile_definitions(cairn_odometry PUBLIC CAIRN_MAX_DBC_MESSAGES=${CAIRN_MAX_DBC_MESSAGES}
  CAIRN_MAX_DBC_SIGNALS=${CAIRN_MAX_DBC_SIGNALS})
# cairn_odometry_tracker: samples -> the rover motion model's inputs over the fusion horizon. A library of its own
# because it speaks the estimator's RoverInput (Eigen): the decoder itself stays free of the estimator. Only that
# plain type is used, so the estimator's headers are enough and its library is not linked.
cairn_add_library(cairn_odometry_tracker FSW
  SOURCES src/odometry_tracker.cpp
  DEPS cairn_odometry Eigen3::Eigen)
target_include_directories(cairn_odometry_tracker PUBLIC ${PROJECT_SOURCE_DIR}/fsw/estimation/include)
