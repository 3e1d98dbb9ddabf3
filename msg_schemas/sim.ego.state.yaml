# The exact ego state vector (core.types.EGO_FIELDS) + frame time: what the stack nodes consume.
# nav_msgs/Odometry (/sim/ego/odometry) is published beside it for tools; it cannot carry
# acceleration, steering angle, size or turn signal, and a quaternion does not round-trip yaw
# bit-exactly, so the lock-stepped stack reads this record instead (graph == in-process, bit for bit).
# sensor_msgs/JointState as named values (codecs/named.py): name = the field names below,
# position = their float64 values (exact), so `ros2 topic echo` prints them by name.
topic: /sim/ego/state
type: sensor_msgs/msg/JointState
encoding: named
frame: map
publisher: sim_bridge_node
subscribers: [perception_node, planner_node, risk_node, controller_node]
rate: {hz_sim: 10.0, doc: one per frame}
qos: {history: keep_last, depth: 10, reliability: reliable, durability: volatile}
layout: {height: 1, width: 1}
fields:
  - {name: t, dtype: float64, unit: s, doc: "episode-local sim time of the observation (Observation.t, exact)"}
  - {name: frame, dtype: float64, unit: "1", integer: true, range: [0, 1.0e9], doc: "frame index in the episode (0 = after reset)"}
  - {name: episode, dtype: float64, unit: "1", integer: true, range: [0, 1.0e9], doc: "episode index in this bridge run (stages reset when it changes)"}
  - {name: x, dtype: float64, unit: m}
  - {name: y, dtype: float64, unit: m}
  - {name: yaw, dtype: float64, unit: rad, doc: CCW from +x}
  - {name: vx, dtype: float64, unit: m/s, doc: map frame}
  - {name: vy, dtype: float64, unit: m/s, doc: map frame}
  - {name: ax, dtype: float64, unit: m/s^2, doc: map frame}
  - {name: ay, dtype: float64, unit: m/s^2, doc: map frame}
  - {name: yaw_rate, dtype: float64, unit: rad/s}
  - {name: speed, dtype: float64, unit: m/s, range: [0, .inf]}
  - {name: steer, dtype: float64, unit: rad, doc: front wheel angle applied}
  - {name: length, dtype: float64, unit: m, range: [0, .inf]}
  - {name: width, dtype: float64, unit: m, range: [0, .inf]}
  - {name: turn_signal, dtype: float64, unit: "1", integer: true, range: [-1, 1], doc: "-1 right, 0 off, +1 left"}
