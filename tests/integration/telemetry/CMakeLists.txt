# Telemetry interop and end-to-end tests: tshark decodes our packets as CCSDS; encoder -> UDP -> cairn-ground.
set(_emulator "")
if(CMAKE_CROSSCOMPILING_EMULATOR)
  list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " _emulator)
endif()

cairn_add_test(cairn_telemetry_tshark_test
  SOURCES tshark_interop_test.cpp pcap_writer.cpp
  DEPS cairn_telemetry
  LABELS integration heavy)

find_package(nlohmann_json 3 QUIET)
# fork() hangs in the child under qemu-user on the CI machines: the tests that start tshark or cairn-ground skip
# there (checked on the host).
if(CMAKE_CROSSCOMPILING_EMULATOR)
  target_compile_definitions(cairn_telemetry_tshark_test PRIVATE CAIRN_TEST_UNDER_EMULATOR=1)
endif()

if(TARGET cairn-ground AND nlohmann_json_FOUND)
  cairn_add_test(cairn_ground_loopback_test
    SOURCES ground_loopback_test.cpp subprocess.cpp
    DEPS cairn_telemetry cairn_exec nlohmann_json::nlohmann_json
    LABELS integration heavy)
  add_dependencies(cairn_ground_loopback_test cairn-ground)
  cairn_add_test(cairn_ground_station_test
    SOURCES ground_station_test.cpp
    DEPS cairn_ground_core
    LABELS integration)
  cairn_add_test(cairn_ground_dictionary_test
    SOURCES ground_dictionary_test.cpp
    DEPS cairn_ground_core
    LABELS integration)
  target_compile_definitions(cairn_ground_loopback_test PRIVATE
    CAIRN_GROUND_EXE="$<TARGET_FILE:cairn-ground>" CAIRN_EMULATOR="${_emulator}"
    $<$<BOOL:${CMAKE_CROSSCOMPILING_EMULATOR}>:CAIRN_TEST_UNDER_EMULATOR=1>)
else()
  message(STATUS "cairn_ground_loopback_test: cairn-ground is not built (tools off or no nlohmann-json)")
endif()
