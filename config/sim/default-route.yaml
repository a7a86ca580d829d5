# The default Mars-yard route of `cairn-sim rover` (preset mars-yard; the built-in route equals this file,
# tests/unit/sim/test_rover_route.cpp checks it). About 105 m in about 110 s: out along +x, a 180-degree arc
# back, a stop and a point turn, a quarter arc onto the outbound track, which the last straight re-drives so
# that early landmarks are seen again. 1.1 m/s keeps the demo (render + real-time replay) short.
# Segment types: straight (length m, speed m/s), arc (radius m, angle_deg + = left, speed m/s),
# point_turn (angle_deg + = left, rate_deg_s), stop (duration s). ramp_time: seconds each change of speed or
# yaw rate takes (raised-cosine smoothing: no velocity steps).
name: mars-yard
ramp_time: 3.5
segments:
  - {type: straight, length: 28, speed: 1.1}
  - {type: arc, radius: 9, angle_deg: 180, speed: 1.0}
  - {type: straight, length: 18, speed: 1.1}
  - {type: stop, duration: 3}
  - {type: point_turn, angle_deg: 90, rate_deg_s: 20}
  - {type: straight, length: 9, speed: 1.1}
  - {type: arc, radius: 9, angle_deg: 90, speed: 1.0}
  - {type: straight, length: 8, speed: 1.1}
