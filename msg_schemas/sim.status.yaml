# Episode progress of the bridge: one record per frame (and one final record per episode).
# sensor_msgs/JointState as named values (codecs/named.py): name = the field names below,
# position = their float64 values, so `ros2 topic echo` prints them by name.
topic: /sim/status
type: sensor_msgs/msg/JointState
encoding: named
frame: map
publisher: sim_bridge_node
subscribers: ["tools, launcher progress"]
rate: {hz_sim: 10.0, doc: "one per frame + one when an episode ends (outcome >= 0)"}
qos: {history: keep_last, depth: 10, reliability: reliable, durability: volatile}
layout: {height: 1, width: 1}
fields:
  - {name: episode, dtype: float64, unit: "1", integer: true, range: [0, 1.0e9]}
  - {name: seed, dtype: float64, unit: "1", integer: true}
  - {name: frame, dtype: float64, unit: "1", integer: true, range: [0, 1.0e9]}
  - {name: sim_time, dtype: float64, unit: s, doc: episode-local sim time}
  - {name: outcome, dtype: float64, unit: "1", integer: true, range: [-1, 3], doc: "-1 running, else index in core.types.OUTCOMES (success, collision, timeout, offroad)"}
  - {name: episodes_done, dtype: float64, unit: "1", integer: true, range: [0, 1.0e9]}
  - {name: episodes_total, dtype: float64, unit: "1", integer: true, range: [0, 1.0e9]}
  - {name: sync_timeouts, dtype: float64, unit: "1", integer: true, range: [0, 1.0e15], doc: "frames stepped with the safe command because /control/command did not arrive in time"}
