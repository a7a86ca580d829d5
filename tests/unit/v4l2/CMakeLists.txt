# The fake V4L2 device; the clocks of the driver tests are in tests/support.

add_library(cairn_test_fake_v4l2 STATIC fake_v4l2_device.cpp)
target_include_directories(cairn_test_fake_v4l2 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cairn_test_fake_v4l2 PUBLIC cairn_flags cairn_v4l2)

cairn_add_test(cairn_test_camera_pool
  SOURCES frame_pool_test.cpp mono_convert_test.cpp
  DEPS cairn_camera_pool ALLOC_GUARD)
cairn_add_test(cairn_test_v4l2
  SOURCES v4l2_camera_test.cpp
  DEPS cairn_v4l2 cairn_test_fake_v4l2 cairn_test_fakes)
cairn_add_test(cairn_test_v4l2_no_heap
  SOURCES v4l2_no_heap_test.cpp
  DEPS cairn_v4l2 cairn_test_fake_v4l2 cairn_test_fakes ALLOC_GUARD)
# Runs only where /dev/video0 exists (vivid); skips visibly elsewhere.
cairn_add_test(cairn_test_v4l2_real_device
  SOURCES v4l2_real_device_test.cpp
  DEPS cairn_v4l2 cairn_clock LABELS unit hil)
