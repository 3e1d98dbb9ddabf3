# The spatial-temporal graph G_{t-T_h:t} of eq. 1 (core.perception.features.Graph), camera-FOV filtered.
# Organised cloud: row i = history slot (0 oldest .. T_h-1 = time t), column j = graph node
# (j = 0 the ego, id -1, then ascending object id).
topic: /perception/graph
type: sensor_msgs/msg/PointCloud2
encoding: records
frame: map
publisher: perception_node
subscribers: [prediction_node, risk_node, planner_node]   # risk_node only with motion_check (the AEB), crossing_check (the yield gate) or anomaly.enabled (the risk-constrained response), planner_node only with pass_blocked
rate: {hz_sim: 10.0, doc: one per frame}
qos: {history: keep_last, depth: 10, reliability: reliable, durability: volatile}
layout: {height: T_h, width: "N graph nodes (>= 1)"}
fields:
  - {name: t, dtype: float64, unit: s, doc: "Graph.t, episode-local time of the newest slot (same in every point)"}
  - {name: t_index, dtype: float64, unit: "1", integer: true, range: [0, 1.0e6], doc: history slot i}
  - {name: node_id, dtype: float64, unit: "1", integer: true, range: [-1, 9.0e15], doc: "Graph.ids[j]"}
  - {name: valid, dtype: float64, unit: "1", integer: true, range: [0, 1], doc: "Graph.mask[i, j]"}
  - {name: x, dtype: float64, unit: m}
  - {name: y, dtype: float64, unit: m}
  - {name: yaw, dtype: float64, unit: rad}
  - {name: vx, dtype: float64, unit: m/s}
  - {name: vy, dtype: float64, unit: m/s}
  - {name: ax, dtype: float64, unit: m/s^2}
  - {name: ay, dtype: float64, unit: m/s^2}
  - {name: wx, dtype: float64, unit: 1/s, doc: "omega^x = -yaw_rate sin(yaw)"}
  - {name: wy, dtype: float64, unit: 1/s, doc: "omega^y = yaw_rate cos(yaw)"}
  - {name: p, dtype: float64, unit: "1", doc: "driving direction / turn signal (-1, 0, +1)"}
  - {name: length, dtype: float64, unit: m, range: [0, .inf], doc: "Graph.sizes[j, 0]"}
  - {name: width, dtype: float64, unit: m, range: [0, .inf], doc: "Graph.sizes[j, 1]"}
