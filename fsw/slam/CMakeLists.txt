# cairn_slam: the rover's frame pipeline (association, RANSAC, landmark lifecycle, rigid bodies, lost mode with
# relocalisation) and the one fusion loop that the estimate task of cairn-fsw, cairn-slam and the replay tests run.
# It sits above fsw/estimation (the filters, which know nothing of images) and fsw/vision (lenses and features).
file(GLOB CAIRN_SLAM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
cairn_add_library(cairn_slam FSW SOURCES ${CAIRN_SLAM_SOURCES}
  DEPS cairn_estimation cairn_vision cairn_odometry cairn_odometry_tracker cairn_integrity cairn_core Eigen3::Eigen)
