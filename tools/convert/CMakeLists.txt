# cairn-convert: EuRoC, KITTI and VAMR folders into the recording format. Needs libpng (Debian libpng-dev) and
# libjpeg-turbo (libjpeg62-turbo-dev, CMake's FindJPEG) for the images and yaml-cpp for EuRoC's sensor.yaml;
# without them the tool is not built (and its tests skip).
# The recording writer (recording.yaml, camera0/, groundtruth.tum) needs neither: cairn-sim links it too.
cairn_add_library(cairn_recording_writer SOURCES src/recording_writer.cpp DEPS cairn_replay)
find_package(PNG QUIET)
find_package(JPEG QUIET)
if(NOT PNG_FOUND OR NOT JPEG_FOUND OR NOT CAIRN_HAVE_YAML)
  message(STATUS "cairn-convert: not built (libpng found: ${PNG_FOUND}, libjpeg: ${JPEG_FOUND}, yaml-cpp: ${CAIRN_HAVE_YAML})")
  return()
endif()
cairn_add_library(cairn_convert
  SOURCES src/png_reader.cpp src/camera_writer_png.cpp src/imu_can_log.cpp src/euroc.cpp src/kitti.cpp
          src/convert_main.cpp src/real_data.cpp src/jpeg_reader.cpp src/vamr.cpp
  DEPS cairn_mrclam cairn_recording_writer cairn_replay cairn_candump cairn_odometry PNG::PNG JPEG::JPEG yaml-cpp)
add_executable(cairn-convert src/main.cpp)
target_link_libraries(cairn-convert PRIVATE cairn_convert)
