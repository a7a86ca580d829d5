# Victoria Park (../shared/data/victoria-park) through cairn's path: ACKERMANN CAN frames, laser tree detections,
# gated nearest-neighbour EKF-SLAM over the full 1550 s, scored against GPS (docs/real-data.md).
if(NOT TARGET cairn_mrclam)
  return()  # tools not built (CAIRN_BUILD_TOOLS=OFF or no yaml-cpp)
endif()
cairn_add_test(test_victoria_slam SOURCES test_victoria_slam.cpp DEPS cairn_mrclam ALLOC_GUARD
  LABELS integration heavy)
