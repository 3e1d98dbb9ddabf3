# Collision risk of the current plan against the predicted neighbour boxes (core.risk.RiskAssessment).
# One record with typed named fields and a header: the same codec path as every other record;
# no common_interfaces message has these fields (a PointStamped would leave the risk unnamed).
# per_step_cost / agent_risk arrays are not carried (decoded empty).
# sensor_msgs/JointState as named values (codecs/named.py): name = the field names below,
# position = their float64 values (first_conflict_time inf = none), printed by name by `ros2 topic echo`.
topic: /risk/assessment
type: sensor_msgs/msg/JointState
encoding: named
frame: map
publisher: risk_node
subscribers: [controller_node]
rate: {hz_sim: 10.0, doc: one per frame}
qos: {history: keep_last, depth: 10, reliability: reliable, durability: volatile}
layout: {height: 1, width: 1}
fields:
  - {name: risk, dtype: float64, unit: "1", range: [0, .inf], doc: ">= 0, 0 = no predicted overlap"}
  - {name: first_conflict_time, dtype: float64, unit: s, allow_inf: true, range: [0, .inf], doc: "from t; inf if none"}
  - {name: first_conflict_index, dtype: float64, unit: "1", integer: true, range: [-1, 1.0e9], doc: "prediction row, -1 if none"}
  - {name: first_conflict_id, dtype: float64, unit: "1", integer: true, range: [-1, 9.0e15], doc: "object id, -1 if none"}
  - {name: first_conflict_step, dtype: float64, unit: "1", integer: true, range: [-1, 1.0e6], doc: "k, -1 if none"}
  - {name: min_distance, dtype: float64, unit: m, allow_inf: true, range: [0, .inf], doc: "closest centre distance, inf if none"}
  - {name: min_gap, dtype: float64, unit: m, allow_inf: true, doc: "smallest SAT separation (<= 0 on overlap), inf if none"}
  - {name: motion_conflict_time, dtype: float64, unit: s, allow_inf: true, range: [0, .inf], doc: "first overlap of the ego at its current yaw rate, speed, accel (AEB view); inf if none"}
  - {name: motion_conflict_queued, dtype: float64, unit: "1", integer: true, range: [0, 1], doc: "1: that overlap's vehicle stands in the ego's lane ahead (a queue; core.risk.standing_ahead)"}
  - {name: crossing_conflict_time, dtype: float64, unit: s, allow_inf: true, range: [0, .inf], doc: "first overlap of the ego going on along its route now (core.risk.route_poses; the yield gate's gap test); inf if none or no crossing check"}
  - {name: crossing_conflict_standing, dtype: float64, unit: "1", integer: true, range: [0, 1], doc: "1: that overlap's vehicle stands (core.risk.standing): the way through the junction is blocked"}
