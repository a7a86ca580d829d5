# fsw/telemetry: CCSDS Space Packets (133.0-B-2) with CUC time (301.0-B-4) and a CRC-16/CCITT-FALSE trailer;
# encoders into caller-provided buffers and a validating decoder (ground tool, fuzzing). Layouts: docs/telemetry-icd.md.
# MAVLink 2 HEARTBEAT and ODOMETRY frames for autopilots (docs/mavlink.md).
cairn_add_library(cairn_telemetry FSW
  SOURCES src/space_packet.cpp src/encoder.cpp src/decoder.cpp src/health_fill.cpp src/mavlink.cpp
          src/mavlink_odometry.cpp
  DEPS cairn_exec cairn_hal cairn_core)
