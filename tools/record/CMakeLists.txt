# cairn-record: CAN and camera from the real drivers into the recording format (docs/recording-format.md).
cairn_add_library(cairn_recorder SOURCES src/recorder.cpp
  DEPS cairn_recording_writer cairn_replay cairn_candump cairn_hal)
add_executable(cairn-record src/main.cpp)
target_link_libraries(cairn-record PRIVATE cairn_recorder cairn_socketcan cairn_v4l2 cairn_clock)
if(CAIRN_HAVE_ARAVIS)
  target_link_libraries(cairn-record PRIVATE cairn_aravis)
  target_compile_definitions(cairn-record PRIVATE CAIRN_RECORD_HAVE_ARAVIS=1)
endif()
