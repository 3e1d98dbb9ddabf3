# map -> ego_vehicle at the ego's pose, every frame: what /tf would carry. Not /tf itself because
# tf2_msgs/TFMessage has no PyPI wheel (no type support to publish it); the bag recorder writes
# these as /tf TFMessages (ros/bag.py), which RViz / Foxglove / `ros2 bag play` read as TF.
topic: /sim/tf
type: geometry_msgs/msg/TransformStamped
encoding: transform
frame: map
child_frame: ego_vehicle
publisher: sim_bridge_node
subscribers: ["tools; bags: /tf"]
rate: {hz_sim: 10.0, doc: one per frame}
qos: {history: keep_last, depth: 10, reliability: reliable, durability: volatile}
fields:
  - {name: transform.translation.x, dtype: float64, unit: m}
  - {name: transform.translation.y, dtype: float64, unit: m}
  - {name: transform.rotation, dtype: quaternion, unit: "1", doc: "yaw about +z"}
