# cairn-bench-real-data: MRCLAM Dataset 6 (5 robots) and Victoria Park through the CAN decoder, the planar
# motion models and the range-bearing EKF-SLAM (docs/real-data.md); prints both reports and writes the JSON keys.
if(NOT TARGET cairn_mrclam)
  return()  # tools not built (no yaml-cpp)
endif()
cairn_add_bench(real-data SOURCES real_data_bench.cpp DEPS cairn_mrclam cairn_alloc_guard)
