# Predicted neighbour poses (core.prediction.stage.Prediction): organised cloud, row a = agent (graph rows
# 1.., ascending id), column k = step k+1 at t + (k+1) dt. 0 rows when no neighbour is perceived.
topic: /prediction/trajectories
type: sensor_msgs/msg/PointCloud2
encoding: records
frame: map
publisher: prediction_node
subscribers: [risk_node]
rate: {hz_sim: 10.0, doc: one per frame}
qos: {history: keep_last, depth: 10, reliability: reliable, durability: volatile}
layout: {height: "N-1 agents (0 allowed)", width: T_f}
fields:
  - {name: agent_id, dtype: float64, unit: "1", integer: true, range: [0, 9.0e15], doc: "Prediction.ids[a]"}
  - {name: step, dtype: float64, unit: "1", integer: true, range: [1, 1.0e6], doc: "k + 1"}
  - {name: x, dtype: float64, unit: m}
  - {name: y, dtype: float64, unit: m}
  - {name: yaw, dtype: float64, unit: rad}
  - {name: length, dtype: float64, unit: m, range: [0, .inf], doc: "Prediction.sizes[a, 0]"}
  - {name: width, dtype: float64, unit: m, range: [0, .inf], doc: "Prediction.sizes[a, 1]"}
