# The ego scene latent c_t of eq. 3 (Prediction.latent), one point per dimension. A PointCloud2
# because it carries a header (lockstep needs the stamp); Float32MultiArray has none.
# D = 0 (an empty cloud, width 0) for the cv / ctrv predictors, which have no latent.
topic: /prediction/latent
type: sensor_msgs/msg/PointCloud2
encoding: records
frame: map
publisher: prediction_node
subscribers: [planner_node, controller_node]
rate: {hz_sim: 10.0, doc: one per frame}
qos: {history: keep_last, depth: 10, reliability: reliable, durability: volatile}
layout: {height: 1, width: "D (0 for cv / ctrv)"}
fields:
  - {name: c, dtype: float32, unit: "1", doc: "c_t[i]"}
