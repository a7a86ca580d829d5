# Replay driver: hal::CanBus from a candump -L log, hal::Camera from a recording's camera folder, and the
# recording's clock (fast logical time or real time). Reads the recording format of docs/recording-format.md.
cairn_add_library(cairn_replay FSW
  SOURCES src/line_reader.cpp src/candump_reader.cpp src/replay_can_bus.cpp src/pgm.cpp src/replay_camera.cpp
          src/replay_clock.cpp src/recording.cpp
  DEPS cairn_hal cairn_candump cairn_socketcan cairn_clock cairn_camera_pool)
