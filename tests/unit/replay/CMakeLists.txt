cairn_add_test(cairn_replay_test
  SOURCES line_reader_test.cpp replay_can_bus_test.cpp replay_camera_test.cpp replay_clock_test.cpp
  DEPS cairn_replay ALLOC_GUARD)
# qemu-aarch64-static 7.2 hangs inside pthread_create (tests/unit/core): the camera's prefetch tests, which start its
# reader thread, skip in cross builds and run natively on the host and on a real target.
target_compile_definitions(cairn_replay_test PRIVATE CAIRN_TEST_CROSS_BUILD=$<BOOL:${CMAKE_CROSSCOMPILING}>)

if(TARGET cairn_replay_player)
  cairn_add_test(cairn_replay_tool_test SOURCES replay_tool_test.cpp DEPS cairn_replay_player)
endif()

# cairn-convert on the shared data: writes ~100 MB of PGM frames, so it is heavy (skipped under qemu).
if(TARGET cairn_convert)
  cairn_add_test(cairn_convert_test SOURCES convert_test.cpp convert_vamr_test.cpp
    DEPS cairn_convert cairn_odometry cairn_vision yaml-cpp
    LABELS unit heavy)
  # The PGM pixels against an independent PNG and JPEG decoder (OpenCV as a test oracle).
  cairn_add_test(cairn_convert_pixels_test SOURCES convert_pixels_test.cpp DEPS cairn_convert OPENCV)
endif()
