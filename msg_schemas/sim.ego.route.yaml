# The ego route centreline of the current episode (latched: late joiners get it).
topic: /sim/ego/route
type: nav_msgs/msg/Path
encoding: route_path
frame: map
publisher: sim_bridge_node
subscribers: [planner_node, controller_node, risk_node, perception_node]   # risk_node only with crossing_check (the yield gate), perception_node only with a sensing stress (the episode seed)
rate: {per_episode: true, doc: "once per episode, before its frame 0; header.stamp = stamp of frame 0"}
qos: {history: keep_last, depth: 1, reliability: reliable, durability: transient_local}
fields:
  - {name: "poses[i].pose.position.x", dtype: float64, unit: m, doc: "Route.centerline[i, 0] (exact)"}
  - {name: "poses[i].pose.position.y", dtype: float64, unit: m, doc: "Route.centerline[i, 1] (exact)"}
  - {name: "poses[i].pose.orientation", dtype: quaternion, unit: "1", doc: "tangent yaw of segment i (last point: previous segment)"}
  - {name: "poses[i].header", dtype: header, unit: "-", doc: "same stamp and frame as the Path"}
