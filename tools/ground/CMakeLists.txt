# cairn-ground: the ground station. Receives cairn telemetry over UDP, checks CRCs and sequence counts, records
# poses (TUM) and health (CSV), and writes a JSON summary. Ground side: may allocate, uses POSIX sockets.
# With libwebsockets (Debian libwebsockets-dev) it also serves the Open MCT station (--serve).
find_package(nlohmann_json 3 QUIET)
if(NOT nlohmann_json_FOUND)
  message(STATUS "cairn-ground: nlohmann-json not found; the tool is not built")
  return()
endif()
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(LIBWEBSOCKETS QUIET IMPORTED_TARGET libwebsockets)
endif()
set(ground_sources src/ground_station.cpp src/listen_address.cpp src/telemetry_dictionary.cpp)
if(LIBWEBSOCKETS_FOUND)
  list(APPEND ground_sources src/station_server.cpp)
endif()
cairn_add_library(cairn_ground_core SOURCES ${ground_sources} DEPS cairn_telemetry nlohmann_json::nlohmann_json)
add_executable(cairn-ground src/main.cpp)
target_link_libraries(cairn-ground PRIVATE cairn_ground_core)
# Read by tests/integration/ground_station_browser.
set(CAIRN_GROUND_SERVE ${LIBWEBSOCKETS_FOUND} CACHE INTERNAL "cairn-ground has --serve (libwebsockets)")
if(LIBWEBSOCKETS_FOUND)
  target_link_libraries(cairn_ground_core PUBLIC PkgConfig::LIBWEBSOCKETS)
  target_compile_definitions(cairn-ground PRIVATE CAIRN_GROUND_SERVE=1
    CAIRN_STATION_DEFAULT_DIR="${CMAKE_CURRENT_SOURCE_DIR}/station"
    CAIRN_OPENMCT_DEFAULT_DIR="${PROJECT_SOURCE_DIR}/toolchain/node/node_modules/openmct/dist")
else()
  message(STATUS "cairn-ground: libwebsockets not found; built without --serve (the Open MCT station)")
  target_compile_definitions(cairn-ground PRIVATE CAIRN_GROUND_SERVE=0)
endif()
