# The planned ego trajectory as a standard Path with time-stamped poses (RViz, other stacks).
# poses[k].header.stamp = time of the plan point (plan t0 + times[k]) on the run-global clock;
# speed v[k] is the ds/dt between consecutive stamps. The stack reads the exact record
# /planning/trajectory/points (Path has no speed field and quaternions do not round-trip yaw).
topic: /planning/trajectory
type: nav_msgs/msg/Path
encoding: plan_path
frame: map
publisher: planner_node
subscribers: ["tools"]
rate: {hz_sim: 10.0, doc: "one per frame (the held plan is re-published between replans; header.stamp = frame)"}
qos: {history: keep_last, depth: 10, reliability: reliable, durability: volatile}
fields:
  - {name: "poses[k].header.stamp", dtype: time, unit: s, doc: "absolute time of point k"}
  - {name: "poses[k].pose.position.x", dtype: float64, unit: m}
  - {name: "poses[k].pose.position.y", dtype: float64, unit: m}
  - {name: "poses[k].pose.orientation", dtype: quaternion, unit: "1", doc: "yaw[k] about +z"}
