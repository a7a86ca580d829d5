# MRCLAM Dataset 6 (../shared/data/mrclam-ds6) through cairn's CAN path: encode, replay, dead-reckon, ATE.
if(NOT TARGET cairn_mrclam)
  return()  # tools not built (CAIRN_BUILD_TOOLS=OFF or no yaml-cpp)
endif()
cairn_add_test(test_mrclam_dead_reckoning SOURCES test_mrclam_dead_reckoning.cpp DEPS cairn_mrclam
  LABELS integration heavy)
cairn_add_test(test_mrclam_slam SOURCES test_mrclam_slam.cpp DEPS cairn_mrclam ALLOC_GUARD LABELS integration)
