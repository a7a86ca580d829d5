# drivers/common: what every camera driver shares: the mono8 frame pool and the pixel conversion to mono8
# (V4L2, Aravis and the replay camera link it).
cairn_add_library(cairn_camera_pool FSW
  SOURCES src/frame_pool.cpp src/mono_convert.cpp
  DEPS cairn_hal)
