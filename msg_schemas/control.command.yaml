# The low-level command for frame k (core.types.CMD_FIELDS), stamped with frame k's stamp.
# Named values in a header-stamped JointState (no Ackermann message in common_interfaces; a
# TwistStamped has no brake or turn-signal slot). Out-of-range values are rejected, not clipped.
# sensor_msgs/JointState as named values (codecs/named.py): name = [steer, throttle, brake,
# turn_signal], position = their float64 values, so `ros2 topic echo` prints them by name
# (no Ackermann message in common_interfaces; a TwistStamped has no brake or turn-signal slot).
topic: /control/command
type: sensor_msgs/msg/JointState
encoding: named
frame: ego_vehicle
publisher: controller_node
subscribers: [sim_bridge_node]
rate: {hz_sim: 10.0, doc: "one per frame (synchronous mode: the bridge waits for it)"}
qos: {history: keep_last, depth: 10, reliability: reliable, durability: volatile}
layout: {height: 1, width: 1}
fields:
  - {name: steer, dtype: float64, unit: "1", range: [-1, 1], doc: "normalised; x MAX_STEER = pi/4 rad front wheel angle"}
  - {name: throttle, dtype: float64, unit: "1", range: [0, 1], doc: "x MAX_ACCEL = 5 m/s^2"}
  - {name: brake, dtype: float64, unit: "1", range: [0, 1], doc: "x MAX_BRAKE = 8 m/s^2 deceleration"}
  - {name: turn_signal, dtype: float64, unit: "1", integer: true, range: [-1, 1], doc: "-1 right, 0 off, +1 left"}
