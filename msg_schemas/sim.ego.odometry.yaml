# Standard ego odometry for tools (RViz/Foxglove, other stacks). REP-105: twist in child frame.
topic: /sim/ego/odometry
type: nav_msgs/msg/Odometry
encoding: odometry
frame: map
child_frame: ego_vehicle
publisher: sim_bridge_node
subscribers: ["tools (the stack reads /sim/ego/state)"]
rate: {hz_sim: 10.0, doc: one per frame}
qos: {history: keep_last, depth: 10, reliability: reliable, durability: volatile}
fields:
  - {name: pose.pose.position.x, dtype: float64, unit: m}
  - {name: pose.pose.position.y, dtype: float64, unit: m}
  - {name: pose.pose.position.z, dtype: float64, unit: m, doc: always 0}
  - {name: pose.pose.orientation, dtype: quaternion, unit: "1", doc: "yaw about +z: (0, 0, sin(yaw/2), cos(yaw/2))"}
  - {name: twist.twist.linear.x, dtype: float64, unit: m/s, doc: "forward speed in ego_vehicle (vx cos yaw + vy sin yaw)"}
  - {name: twist.twist.linear.y, dtype: float64, unit: m/s, doc: "lateral (slip) speed in ego_vehicle (-vx sin yaw + vy cos yaw)"}
  - {name: twist.twist.angular.z, dtype: float64, unit: rad/s, doc: yaw rate}
  - {name: "*.covariance", dtype: float64, unit: "-", doc: "all zero (ground truth)"}
