# drivers/fault: fault-injecting decorators of hal devices (CAN bus, camera, clock, datagram link) for replay and
# bench runs. Seeded and scheduled, so a faulty run is as reproducible as a clean one.
cairn_add_library(cairn_fault FSW
  SOURCES src/fault_can_bus.cpp src/fault_camera.cpp
  DEPS cairn_hal cairn_core cairn_camera_pool)
