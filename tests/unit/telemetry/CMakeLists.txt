cairn_add_test(cairn_telemetry_test
  SOURCES crc16_test.cpp space_packet_test.cpp packets_test.cpp health_fill_test.cpp mavlink_test.cpp map_packet_test.cpp
  DEPS cairn_telemetry
  ALLOC_GUARD)
