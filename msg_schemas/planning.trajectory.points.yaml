# The exact planned trajectory (core.trajectory.PlannedTrajectory), one point per plan sample.
# header.stamp = the frame this plan is valid for (the held plan is re-published every frame).
# s, d, a are optional (nullable): a column of NaN means the planner did not provide it.
topic: /planning/trajectory/points
type: sensor_msgs/msg/PointCloud2
encoding: records
frame: map
publisher: planner_node
subscribers: [risk_node, controller_node]
rate: {hz_sim: 10.0, doc: one per frame}
qos: {history: keep_last, depth: 10, reliability: reliable, durability: volatile}
layout: {height: 1, width: "K plan samples (>= 1)"}
fields:
  - {name: t0, dtype: float64, unit: s, doc: "plan start time, episode-local (same in every point)"}
  - {name: time, dtype: float64, unit: s, doc: "times[k], relative to t0"}
  - {name: x, dtype: float64, unit: m}
  - {name: y, dtype: float64, unit: m}
  - {name: yaw, dtype: float64, unit: rad}
  - {name: v, dtype: float64, unit: m/s, range: [0, .inf]}
  - {name: s, dtype: float64, unit: m, nullable: true, doc: "Frenet arc length along the route; NaN in every point = absent (None)"}
  - {name: d, dtype: float64, unit: m, nullable: true, doc: "Frenet lateral offset; NaN in every point = absent"}
  - {name: a, dtype: float64, unit: m/s^2, nullable: true, doc: "longitudinal acceleration; NaN in every point = absent"}
  - {name: manoeuvre, dtype: float64, unit: "1", integer: true, range: [0, 2], doc: "what the plan is for (same in every point): 0 = follow the route lane, 1 = pass a vehicle that blocks it, 2 = hold the room a pass needs behind a vehicle that may block it (core.planning.trajectory.MANOEUVRES)"}
