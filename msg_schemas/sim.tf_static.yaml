# ego_vehicle -> sim_camera, the sensor mount (SensorRig.mount_x_m ahead of the centre, looking
# along the heading): what /tf_static would carry (see sim.tf.yaml why not /tf_static itself;
# bags: /tf_static). Latched: one message per bridge run.
topic: /sim/tf_static
type: geometry_msgs/msg/TransformStamped
encoding: transform
frame: ego_vehicle
child_frame: sim_camera
publisher: sim_bridge_node
subscribers: ["tools; bags: /tf_static"]
rate: {per_episode: true, doc: once (transient local)}
qos: {history: keep_last, depth: 1, reliability: reliable, durability: transient_local}
fields:
  - {name: transform.translation.x, dtype: float64, unit: m, doc: mount_x_m}
  - {name: transform.rotation, dtype: quaternion, unit: "1", doc: identity}
