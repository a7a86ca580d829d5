# cairn_estimation: the filters (EKF-SLAM state storage, motion and measurement models, batched update, landmark
# lifecycle and rigid-body landmarks). It knows nothing of images or features: fsw/slam drives it from those.
# Every source in src/ joins the library, so new model files need no CMake edit.
file(GLOB CAIRN_ESTIMATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
cairn_add_library(cairn_estimation FSW SOURCES ${CAIRN_ESTIMATION_SOURCES} DEPS cairn_core Eigen3::Eigen)
# Host-tuning flags for benchmarking only: the flight binary must run on other machines, so this is off.
option(CAIRN_ESTIMATION_NATIVE "Build cairn_estimation with -march=native (benchmarks on this host only)" OFF)
if(CAIRN_ESTIMATION_NATIVE)
  target_compile_options(cairn_estimation PUBLIC -march=native)
endif()
# GCC 12 reports Eigen's SelfAdjointEigenSolver on bounded-size (stack) matrices as maybe-uninitialised inside
# Eigen's own packet loads: a known false positive of that compiler, kept to the one file that uses it.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/covariance_audit.cpp PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
endif()
