# Simulation clock: every node with use_sim_time:=true follows it.
topic: /clock
type: rosgraph_msgs/msg/Clock
encoding: clock
frame: null                # Clock carries no header
publisher: sim_bridge_node
subscribers: ["every node with use_sim_time"]
rate: {hz_sim: 10.0, doc: "one message per sim frame, before the frame's data"}
qos: {history: keep_last, depth: 10, reliability: reliable, durability: volatile}
doc: >
  clock = the run-global stamp of the frame about to be published. Stamps are monotonic across the
  episodes of one bridge run: episode e starts 1 s after the end of episode e-1 (the first at 1 s),
  stamp = episode_base + round(t * 1e9) ns with t the episode-local sim time.
