# Health of every node (readiness, frames, rejected messages, timeouts, stale inputs).
topic: /diagnostics
type: diagnostic_msgs/msg/DiagnosticArray
encoding: diagnostics
frame: null
publisher: every node
subscribers: [sim_bridge_node]
rate: {hz_wall: 1.0, doc: "1 Hz wall clock (steady timer), plus immediately on readiness change and on the first reject"}
qos: {history: keep_last, depth: 50, reliability: reliable, durability: volatile}
status:
  name: "<node name>"                 # e.g. perception_node
  hardware_id: stgat_hrl_ros
  level: "OK (0); WARN (1) when messages were rejected / inputs stale / commands timed out in the last period; ERROR (2) when a stage raised"
  values:                               # KeyValue, integers as decimal strings
    - {key: ready, doc: "1 when every input has a publisher and every data output a subscriber"}
    - {key: frames, doc: "frames processed (stage steps)"}
    - {key: rejected_total, doc: "messages rejected by the codec (all topics)"}
    - {key: "rejected/<topic>", doc: "rejected per input topic"}
    - {key: last_reject, doc: "CodecError text of the newest reject"}
    - {key: stage_errors, doc: "exceptions raised by the core stage (frame skipped)"}
    - {key: "(sim_bridge_node) episode, frame, sync_timeouts, episodes_done", doc: "bridge progress"}
    - {key: "(controller_node) stale_brakes", doc: "safe commands sent because inputs went stale"}
