# The Open MCT station in headless Chromium: cairn-ground --serve, a fast replay by cairn-fsw, puppeteer-core.
# Needs the libwebsockets build of cairn-ground, toolchain/node (toolchain/run setup) and a host build.
if(TARGET cairn-ground AND TARGET cairn-fsw AND CAIRN_GROUND_SERVE AND NOT CMAKE_CROSSCOMPILING_EMULATOR)
  cairn_add_test(ground_station_browser_test
    SOURCES ground_station_browser_test.cpp ${PROJECT_SOURCE_DIR}/tests/integration/telemetry/subprocess.cpp
    DEPS cairn_test_recording
    LABELS integration)
  target_include_directories(ground_station_browser_test PRIVATE
    ${PROJECT_SOURCE_DIR}/tests/integration/telemetry ${PROJECT_SOURCE_DIR}/tests/integration/fsw)
  add_dependencies(ground_station_browser_test cairn-fsw cairn-ground)
  target_compile_definitions(ground_station_browser_test PRIVATE
    CAIRN_FSW_EXE="$<TARGET_FILE:cairn-fsw>" CAIRN_GROUND_EXE="$<TARGET_FILE:cairn-ground>"
    CAIRN_BROWSER_CHECK="${CMAKE_CURRENT_SOURCE_DIR}/station_browser_check.cjs"
    CAIRN_TEST_ARTIFACTS="${CMAKE_CURRENT_BINARY_DIR}/artifacts")
else()
  message(STATUS "ground_station_browser_test: needs cairn-ground with libwebsockets, cairn-fsw and a host build")
endif()
