# Ground-truth other vehicles (Observation.objects): one point per vehicle, rows sorted by id.
topic: /sim/objects
type: sensor_msgs/msg/PointCloud2
encoding: records
frame: map
publisher: sim_bridge_node
subscribers: [perception_node]
rate: {hz_sim: 10.0, doc: one per frame}
qos: {history: keep_last, depth: 10, reliability: reliable, durability: volatile}
layout: {height: 1, width: "N other vehicles (0 allowed)"}
fields:
  - {name: id, dtype: float64, unit: "1", integer: true, range: [0, 9.0e15], doc: stable id for the episode}
  - {name: x, dtype: float64, unit: m}
  - {name: y, dtype: float64, unit: m}
  - {name: yaw, dtype: float64, unit: rad}
  - {name: vx, dtype: float64, unit: m/s}
  - {name: vy, dtype: float64, unit: m/s}
  - {name: ax, dtype: float64, unit: m/s^2}
  - {name: ay, dtype: float64, unit: m/s^2}
  - {name: yaw_rate, dtype: float64, unit: rad/s}
  - {name: length, dtype: float64, unit: m, range: [0, .inf]}
  - {name: width, dtype: float64, unit: m, range: [0, .inf]}
  - {name: turn_signal, dtype: float64, unit: "1", integer: true, range: [-1, 1], doc: "intended manoeuvre: -1 right, 0 none, +1 left"}
