"""The fault benchmark's rotation, fault moments, recovery test, measurement and summary
(ros/faults.py) without processes; tests/ros/test_ros_watchdogs.py kills real nodes."""
import time

from stgat_hrl_ros.config import BRIDGE_NODE, NODES, STAGE_NODES
from stgat_hrl_ros.ros import faults
from stgat_hrl_ros.ros.faults import ROTATION, _measure, fault_times, rotation, summarise_faults


def test_rotation_gives_every_node_the_same_share_and_kills_no_bridge():
    counts = {n: 0 for n in NODES}
    for k in range(5 * len(ROTATION)):
        n, kind = rotation(k)
        counts[n] += 1
        assert kind in faults.KINDS and not (n == BRIDGE_NODE and kind == "kill")
    assert set(counts.values()) == {10}
    assert {(n, "kill") for n in STAGE_NODES} | {(n, "freeze") for n in NODES} == set(ROTATION)


def test_fault_moments_are_seeded_first_then_gaps():
    a, b, c = fault_times(7, (3.0, 8.0), (4.0, 6.0)), fault_times(7, (3.0, 8.0), (4.0, 6.0)), fault_times(8, (3.0, 8.0), (4.0, 6.0))
    va, vb, vc = [a() for _ in range(4)], [b() for _ in range(4)], [c() for _ in range(4)]
    assert va == vb and va != vc
    assert 3.0 <= va[0] <= 8.0 and all(4.0 <= g <= 6.0 for g in va[1:])


class _Obs(faults.Observer):
    def __init__(self):           # no ROS: only the bookkeeping
        self.node, self.states, self.received, self.episode, self.diag = None, [], 0, -1, {}


def test_recovered_needs_a_fresh_report_from_every_node_with_all_watchdogs_ok():
    o = _Obs()
    t0 = time.time()
    ok = {"ready": "1", "watchdog/inputs": "OK: inputs fresh"}
    for n in NODES:
        o.diag[n] = (t0 + 1.0, dict(ok))
    assert o.recovered(t0)
    o.diag["planner_node"] = (t0 + 0.1, dict(ok))          # reported too soon after the fault's end
    assert not o.recovered(t0)
    o.diag["planner_node"] = (t0 + 1.0, {"watchdog/inputs": "WARN: missing /prediction/context"})
    assert not o.recovered(t0)
    del o.diag["planner_node"]
    assert not o.recovered(t0)


def test_episodes_are_told_apart_by_the_clock_going_back():
    import numpy as np
    from types import SimpleNamespace

    from stgat_hrl_ros.core.types import EGO

    o = _Obs()
    o._decode = lambda m: m
    ego = np.zeros(len(EGO))
    for t in (0.0, 0.1, 0.2, 0.2, 0.0, 0.1):
        o._on_state(SimpleNamespace(t=t, ego=ego))
    assert [s[3] for s in o.states] == [0, 0, 0, 0, 1, 1] and o.episode == 1


def test_braking_time_and_peak_speed_from_the_ego_within_its_episode():
    # (wall, t, speed, episode): 5 m/s, fault at t = 1.0, coasting two frames, then 3 m/s^2
    sp = [5.0] * 11 + [5.0, 5.0, 4.7, 4.4]
    states = [(100.0 + 0.1 * i, round(0.1 * i, 3), v, 0) for i, v in enumerate(sp)]
    m = _measure(states, {"wall": 101.0, "t": 1.0, "speed": 5.0, "index": 11}, 0.1)
    assert m["brake_sim_s"] == 0.2 and m["peak_speed_after"] == 5.0 and m["speed_at_fault"] == 5.0
    assert abs(m["brake_wall_s"] - 0.3) < 1e-9
    # the episode ends before any braking: the next episode's frames are not this fault's
    states2 = states[:13] + [(102.0, 0.0, 9.0, 1), (102.1, 0.1, 0.0, 1)]
    m2 = _measure(states2, {"wall": 101.0, "t": 1.0, "speed": 5.0, "index": 11}, 0.1)
    assert m2["brake_sim_s"] is None and m2["peak_speed_after"] == 5.0


def test_summary_per_kind_and_the_outcome_pairs():
    m = {"brake_sim_s": 0.2, "brake_wall_s": 0.3, "peak_speed_after": 5.4, "speed_at_fault": 5.0,
         "takeover_gap_sim_s": 0.2}
    rows = [dict(node="controller_node", kind="kill", episode=0, seed=1, **m),
            dict(node="planner_node", kind="freeze", episode=1, seed=2, **dict(m, brake_sim_s=None, brake_wall_s=None)),
            dict(node=BRIDGE_NODE, kind="freeze", episode=2, seed=3, **dict(m, brake_sim_s=None, brake_wall_s=None))]
    eps = [{"seed": 1, "outcome": "collision", "sim_time_s": 9.0, "faults": 1, "last_fault_t": 4.0,
            "end_since_last_recovery_s": 2.0},
           {"seed": 2, "outcome": "success", "sim_time_s": 20.0, "faults": 1},
           {"seed": 3, "outcome": "collision", "sim_time_s": 20.0, "faults": 1, "started_during_recovery": True},
           {"seed": 4, "outcome": "success", "sim_time_s": 20.0, "faults": 0}]
    base = {1: {"outcome": "success"}, 2: {"outcome": "timeout"}, 3: {"outcome": "success"}, 4: {"outcome": "success"}}
    s = summarise_faults(rows, eps, base)
    g = s["per_kind"]["controller_node/kill"]
    assert g["faults"] == 1 and g["brake_sim_s"]["max"] == 0.2 and g["speed_rise"]["max"] == 0.4
    assert s["per_kind"]["planner_node/freeze"]["no_brake_seen"] == 1
    assert s["stage_faults_no_brake_seen"] == 1           # the frozen bridge is not a stage fault
    assert s["outcome_without_to_with"] == {"success -> collision": 1, "timeout -> success": 1}
    assert s["collision_with_faults_success_without"] == [
        {"seed": 1, "collision_t": 9.0, "last_fault_t": 4.0, "since_last_recovery_s": 2.0}]
    assert s["episodes_started_during_recovery"] == 1 and s["faults_per_node"]["controller_node"] == 1


def test_the_peak_speed_window_ends_with_the_fault():
    # accelerating before and after a fault at t = 1.0 handed back at 1.5: the resumed driving is not the fault's
    sp = [5.0 + 0.2 * i for i in range(11)] + [7.0, 6.7, 6.4, 6.1, 5.8, 6.5, 7.5, 8.5, 9.5]
    states = [(100.0 + 0.1 * i, round(0.1 * i, 3), v, 0) for i, v in enumerate(sp)]
    f = {"wall": 101.0, "t": 1.0, "speed": 7.0, "index": 11}
    bounded = _measure(states, dict(f, until_t=1.5), 0.1)
    assert bounded["peak_speed_after"] == 7.0 and bounded["peak_window_end_s"] == 0.5
    assert _measure(states, f, 0.1)["peak_speed_after"] == 9.5          # without the bound: 5 s of driving
    # an episode that ends before braking was due is counted apart, not as braking never seen
    ended = _measure(states[:12] + [(102.0, 0.0, 9.0, 1)], f, 0.1)
    assert ended["brake_sim_s"] is None and ended["episode_ended_s"] <= faults.BRAKE_DUE_S
    s = summarise_faults([dict(node="risk_node", kind="kill", episode=0, seed=1, **ended)],
                         [{"seed": 1, "outcome": "success", "sim_time_s": 1.0, "faults": 1}], {})
    assert s["per_kind"]["risk_node/kill"]["ended_before_braking_due"] == 1 and s["stage_faults_no_brake_seen"] == 0


def test_a_take_over_belongs_to_the_fault_it_began_under():
    from stgat_hrl_ros.ros.faults import own_takeovers

    events = [{"t": 2.0}, {"t": 7.3}, {"t": 19.2}]
    # a planner freeze at 7.4 s that the controller's stale brake handled (no take-over of its own),
    # recovered at 11.4 s; the take-over at 19.2 s is a later fault's
    assert own_takeovers(events, {"t": 7.4, "recovered_t": 11.4}) == []
    assert own_takeovers(events, {"t": 7.2, "recovered_t": 11.4}) == [{"t": 7.3}]
    assert own_takeovers(events, {"t": 7.2}) == [{"t": 7.3}, {"t": 19.2}]   # the episode ended before recovery


def _campaign():
    eps = [{"seed": 700000, "outcome": "collision", "sim_time_s": 9.0, "faults": 2, "outcome_without": "success",
            "end_since_last_recovery_s": 2.0},
           {"seed": 700001, "outcome": "success", "sim_time_s": 20.0, "faults": 1, "outcome_without": "success"},
           {"seed": 710000, "outcome": "collision", "sim_time_s": 12.0, "faults": 1, "outcome_without": "success",
            "started_during_recovery": True},
           {"seed": 710001, "outcome": "collision", "sim_time_s": 15.0, "faults": 1, "outcome_without": "success"}]
    return {"benchmark": "faults", "scenario": "fiveway", "policy": "classical", "seed_start": 700000,
            "seed_block": faults.SEED_BLOCK, "time_limit_s": 120.0, "real_time_factor": 1.0, "episodes": eps}


def test_control_drives_each_shards_seeds_again_and_compares_outcomes(monkeypatch):
    graph = {700000: "success", 700001: "success", 710000: "success", 710001: "collision"}
    seen = []

    def fake_shards(specs, log=print):
        seen.extend(specs)
        return [{"launcher_rc": 0, "timed_out": False,
                 "episodes": [{"seed": s, "outcome": graph[s], "sim_time_s": 10.0}
                              for s in range(sp["seed_start"], sp["seed_start"] + sp["episodes"])]} for sp in specs]

    monkeypatch.setattr(faults, "_run_shards", fake_shards)
    out = faults.control_faults(_campaign(), log=lambda s: None)
    assert [(sp["seed_start"], sp["episodes"], sp["control"]) for sp in seen] == [(700000, 2, True), (710000, 2, True)]
    assert [e["outcome_graph_without"] for e in out["episodes"]] == ["success", "success", "success", "collision"]
    c = out["control"]["summary"]
    # the episode begun during a recovery is left out, as in the campaign's own summary
    assert c["episodes_compared"] == 3
    assert c["graph_without_to_with"] == {"success -> collision": 1, "success -> success": 1, "collision -> collision": 1}
    assert c["inprocess_to_graph_without"] == {"success -> success": 2, "success -> collision": 1}
    assert c["collision_with_faults_success_in_graph_without"] == [
        {"seed": 700000, "collision_t": 9.0, "since_last_recovery_s": 2.0}]
    assert "control" not in _campaign()                  # the input record is not changed in place


def test_control_refuses_another_record_and_seeds_it_cannot_replay():
    import pytest

    with pytest.raises(ValueError, match="not a fault-campaign record"):
        faults.control_faults({"benchmark": "evaluate", "episodes": []})
    rec = _campaign()
    rec["episodes"] = [e for e in rec["episodes"] if e["seed"] != 700000]     # block 0 no longer starts at its first seed
    with pytest.raises(ValueError, match="consecutive seeds from 700000"):
        faults.control_faults(rec, log=lambda s: None)


def test_the_observer_takes_every_waiting_frame_before_a_fault_is_stamped(monkeypatch):
    """Frames queued behind a busy bench are all taken by drain(), so the stamp is the newest frame
    (the roundabout campaign stamped a planner freeze at standstill in a car already driving off)."""
    import rclpy
    from types import SimpleNamespace

    import numpy as np

    from stgat_hrl_ros.core.types import EGO

    o = _Obs()
    o._decode = lambda m: m
    queue = []
    for i in range(12):                       # 1.2 s of frames waiting, the car pulling away
        ego = np.zeros(len(EGO))
        ego[EGO["speed"]] = 0.2 * i
        queue.append(SimpleNamespace(t=round(0.1 * i, 3), ego=ego))

    def spin_once(node, timeout_sec=None):    # one waiting callback per call, as rclpy's executor
        if queue:
            o._on_state(queue.pop(0))

    monkeypatch.setattr(rclpy, "spin_once", spin_once)
    spin_once(None)
    assert o.states[-1][1] == 0.0             # what the bench would have stamped
    assert o.drain() == 11 and not queue
    assert o.states[-1][1] == 1.1 and abs(o.states[-1][2] - 2.2) < 1e-9
    assert o.drain() == 0                     # nothing waiting: returns at once
