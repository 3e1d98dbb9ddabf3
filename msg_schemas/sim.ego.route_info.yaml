# Everything of core.types.Route that a Path cannot carry, typed as key/value pairs, latched.
# status[0] describes the route; then one conflict zone each (Route.conflict_zones order), then one
# adjacent lane each (Route.adjacent_lanes order).
topic: /sim/ego/route_info
type: diagnostic_msgs/msg/DiagnosticArray
encoding: route_info
frame: map
publisher: sim_bridge_node
subscribers: [planner_node, controller_node, risk_node, perception_node]   # risk_node only with crossing_check (the yield gate), perception_node only with a sensing stress (the episode seed)
rate: {per_episode: true, doc: "once per episode with /sim/ego/route, same header.stamp"}
qos: {history: keep_last, depth: 1, reliability: reliable, durability: transient_local}
doc: >
  Floats are written with Python repr() (shortest exact round trip), integers as decimal strings,
  booleans as 0/1. Keys not listed are rejected.
route_status:
  name: route
  values:
    - {key: episode, dtype: int, unit: "1"}
    - {key: seed, dtype: int, unit: "1"}
    - {key: route_id, dtype: int, unit: "1", doc: "v^3 of eq. 5"}
    - {key: turn, dtype: int, unit: "1", doc: "-1 right, 0 straight, +1 left"}
    - {key: lane_width, dtype: float, unit: m}
    - {key: speed_limit, dtype: float, unit: m/s}
    - {key: entry, dtype: str, unit: "-"}
    - {key: exit, dtype: str, unit: "-"}
    - {key: n_points, dtype: int, unit: "1", doc: "len(/sim/ego/route poses), checked"}
zone_status:
  name: conflict_zone
  values:
    - {key: s_start, dtype: float, unit: m, doc: arc length along the centreline}
    - {key: s_end, dtype: float, unit: m}
    - {key: ego_has_priority, dtype: int, unit: "1", doc: "0 / 1"}
    - {key: kind, dtype: str, unit: "-", doc: "merge | cross | diverge"}
adjacent_status:
  name: adjacent_lane
  values:
    - {key: s_start, dtype: float, unit: m, doc: arc length along the centreline}
    - {key: s_end, dtype: float, unit: m}
    - {key: offset, dtype: float, unit: m, doc: "its centre's lateral offset from the route lane's, left +"}
