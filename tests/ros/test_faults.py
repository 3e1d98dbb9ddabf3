"""The fault benchmark's plan and measurement (ros/faults.py) without processes: every node and
both kinds in turn, seeded moments, braking read off the ego's speed, the summary per node/kind."""
from stgat_hrl_ros.config import NODES
from stgat_hrl_ros.ros.faults import _measure, plan, summarise_faults


def test_plan_covers_every_node_and_kind_seeded():
    p = plan(12, 100, 3.0, 10.0)
    assert [(f["node"], f["kind"]) for f in p] == [(n, "kill") for n in NODES] + [(n, "freeze") for n in NODES]
    assert all(3.0 <= f["t_fault"] <= 10.0 and 1.0 <= f["freeze_s"] <= 3.0 for f in p)
    assert plan(12, 100, 3.0, 10.0) == p and plan(12, 101, 3.0, 10.0)[0]["t_fault"] != p[0]["t_fault"]


def test_braking_time_and_peak_speed_from_the_ego():
    # (wall, t, speed, stamp): 5 m/s, fault at t = 1.0, coasting two frames, then 3 m/s^2
    sp = [5.0] * 11 + [5.0, 5.0, 4.7, 4.4]
    states = [(100.0 + 0.1 * i, round(0.1 * i, 3), v, i) for i, v in enumerate(sp)]
    m = _measure(states, {"wall": 101.0, "t": 1.0, "speed": 5.0, "index": 11}, 0.1)
    assert m["brake_sim_s"] == 0.2 and m["peak_speed_after"] == 5.0 and m["speed_at_fault"] == 5.0
    assert abs(m["brake_wall_s"] - 0.3) < 1e-9
    rows = [dict(seed=1, node="controller_node", kind="kill", outcome="collision", restarts=1, takeovers=1, **m)]
    s = summarise_faults(rows, {1: {"outcome": "success"}})["controller_node/kill"]
    assert s["faults"] == 1 and s["brake_sim_s_max"] == 0.2 and s["collision_with_fault_success_without"] == 1
    assert s["speed_rise_max"] == 0.0 and s["restarts"] == 1
