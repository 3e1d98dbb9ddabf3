# Beside each /sim/camera/image (same stamp): the heading-up ego view is an orthographic top-down
# camera, so K holds the pixel scale (fx = fy = pixels per metre) and the principal point at the
# ego (width / 2, 3/4 height); no distortion (ros/egoview.camera_info).
topic: /sim/camera/info
type: sensor_msgs/msg/CameraInfo
encoding: camera_info
frame: sim_camera
publisher: sim_bridge_node
subscribers: ["tools"]
rate: {hz_sim: 2.0, doc: "with every /sim/camera/image"}
qos: {history: keep_last, depth: 1, reliability: best_effort, durability: volatile}
fields:
  - {name: k, dtype: float64, unit: "px", doc: "[fx 0 cx; 0 fy cy; 0 0 1], fx = fy = 1 / metres_per_px"}
