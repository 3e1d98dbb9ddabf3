# RViz / Foxglove view of the predictions: one LINE_STRIP per agent (ns "prediction", id = agent
# id), one CUBE per agent at its current box (ns "agents"), DELETEALL first. Visualisation only.
topic: /prediction/markers
type: visualization_msgs/msg/MarkerArray
encoding: markers
frame: map
publisher: prediction_node
subscribers: ["tools"]
rate: {hz_sim: 2.0, doc: "every marker_period frames (default 5 -> 2 Hz sim time)"}
qos: {history: keep_last, depth: 1, reliability: best_effort, durability: volatile}
