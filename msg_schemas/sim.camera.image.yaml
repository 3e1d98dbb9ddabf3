# Camera-style top-down render of the scene (highway-env env.render()). Optional, throttled.
topic: /sim/camera/image
type: sensor_msgs/msg/Image
encoding: image
frame: sim_camera
publisher: sim_bridge_node
subscribers: ["tools"]
rate: {hz_sim: 2.0, doc: "every camera_period frames (default 5 -> 2 Hz sim time) when camera_enabled"}
qos: {history: keep_last, depth: 1, reliability: best_effort, durability: volatile}
fields:
  - {name: encoding, dtype: str, unit: "-", doc: rgb8}
  - {name: data, dtype: uint8, unit: "-", doc: "H x W x 3, row-major, step = 3 W (default 320 x 240: the 640 x 480 render, camera_downsample 2)"}
