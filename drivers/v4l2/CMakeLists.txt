# drivers/v4l2: V4L2 mmap-streaming camera. Its frame pool and pixel conversion are drivers/common's.
cairn_add_library(cairn_v4l2 FSW
  SOURCES src/linux_syscalls.cpp src/v4l2_camera.cpp
  DEPS cairn_hal cairn_camera_pool)
