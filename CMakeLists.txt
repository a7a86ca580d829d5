# cairn: on-board pose estimator for rovers (fixed-memory EKF-SLAM with rigid-body 3D landmarks).
cmake_minimum_required(VERSION 3.25)
project(cairn VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

# ---- Compile-time maxima of the flight software (ARCHITECTURE.md, "Memory") ----
# The default fits a 13-state body, 300 XYZ points and 40 rigid bodies (13 + 900 + 280 = 1193) with headroom.
set(CAIRN_MAX_STATES 1536 CACHE STRING "Maximum EKF state dimension (up to 4096)")
set(CAIRN_MAX_LANDMARKS 512 CACHE STRING "Maximum landmarks of all types in the map")
set(CAIRN_MAX_BODY_POINTS 32 CACHE STRING "Maximum points stored per rigid-body landmark")
set(CAIRN_MAX_DBC_MESSAGES 128 CACHE STRING "Maximum DBC messages the flight program keeps (the configured ones)")
set(CAIRN_MAX_DBC_SIGNALS 1024 CACHE STRING "Maximum signals of the DBC messages the flight program keeps")
if(CAIRN_MAX_STATES GREATER 4096 OR CAIRN_MAX_STATES LESS 64)
  message(FATAL_ERROR "CAIRN_MAX_STATES=${CAIRN_MAX_STATES}: expected 64..4096")
endif()

option(CAIRN_BUILD_TESTS "Build the unit and integration tests" ON)
option(CAIRN_BUILD_TOOLS "Build the ground-side tools" ON)
option(CAIRN_BUILD_BENCH "Build the benchmarks (needs Google Benchmark)" ON)
option(CAIRN_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CAIRN_CCACHE "Compile through ccache when it is installed" ON)

# Three full builds make up the test suite (host, aarch64, sanitizers): a compiler cache makes repeated runs cheap.
if(CAIRN_CCACHE)
  find_program(CCACHE_PROGRAM ccache)
  if(CCACHE_PROGRAM)
    set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
    set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  endif()
endif()

include(cmake/CairnDependencies.cmake)
include(cmake/CairnTargets.cmake)

add_subdirectory(fsw)
add_subdirectory(hal)
add_subdirectory(drivers)
if(CAIRN_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(CAIRN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

include(cmake/CairnSummary.cmake)
