# The default Mars-yard route of `cairn-sim rover` (preset mars-yard; the built-in route equals this file,
# tests/unit/sim/test_rover_route.cpp checks it). About 119 m in about 150 s: out along +x, a 180-degree arc
# back, a stop and a point turn, a quarter arc onto the outbound track, which the last straight re-drives so
# that early landmarks are seen again.
# Segment types: straight (length m, speed m/s), arc (radius m, angle_deg + = left, speed m/s),
# point_turn (angle_deg + = left, rate_deg_s), stop (duration s). ramp_time: seconds each change of speed or
# yaw rate takes (raised-cosine smoothing: no velocity steps).
name: mars-yard
ramp_time: 3.0
segments:
  - {type: straight, length: 35, speed: 0.9}
  - {type: arc, radius: 9, angle_deg: 180, speed: 0.8}
  - {type: straight, length: 25, speed: 0.9}
  - {type: stop, duration: 4}
  - {type: point_turn, angle_deg: 90, rate_deg_s: 20}
  - {type: straight, length: 9, speed: 0.9}
  - {type: arc, radius: 9, angle_deg: 90, speed: 0.8}
  - {type: straight, length: 8, speed: 0.9}
