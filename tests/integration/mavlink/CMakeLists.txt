# cairn's MAVLink 2 frames decoded by node-mavlink (toolchain/node, installed by toolchain/run setup): frames
# encoded from known values, corrupted frames, and a cairn-fsw --replay --mavlink run checked against its CCSDS
# poses. The test skips with a message where node or the npm packages are absent; it runs node and cairn-fsw as
# child processes, so not under qemu (fork there hangs in the child).
find_package(nlohmann_json 3 QUIET)
if(NOT TARGET cairn-fsw OR NOT nlohmann_json_FOUND OR CMAKE_CROSSCOMPILING_EMULATOR)
  message(STATUS "mavlink_decode_test: needs cairn-fsw, nlohmann-json and a host build")
  return()
endif()
cairn_add_test(mavlink_decode_test
  SOURCES mavlink_decode_test.cpp ${PROJECT_SOURCE_DIR}/tests/integration/telemetry/subprocess.cpp
  DEPS cairn_telemetry cairn_test_recording nlohmann_json::nlohmann_json
  LABELS integration)
target_include_directories(mavlink_decode_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/integration/telemetry
                           ${PROJECT_SOURCE_DIR}/tests/integration/fsw)
add_dependencies(mavlink_decode_test cairn-fsw)
target_compile_definitions(mavlink_decode_test PRIVATE CAIRN_FSW_EXE="$<TARGET_FILE:cairn-fsw>")
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(mavlink_decode_test PRIVATE -Wno-maybe-uninitialized)  # std::regex, as cairn_fsw_test
endif()
