"""sim_bridge_node alone, with the test acting as the controller: synchronous mode waits for the
command stamped with the frame, never steps without it (the frame is published again after
sync_timeout_s, counted; after sync_fault_s the episode ends with outcome `fault`), a malformed
command is rejected (counted) and the bridge keeps running; real-time mode steps on the wall clock
without waiting, under the command watchdog."""
import json

import numpy as np
import pytest
from ros_helpers import command_digest, node_cmd, spin_until  # noqa: E402

from stgat_hrl_ros.core.types import EGO_FIELDS
from stgat_hrl_ros.ros import codecs as codec

pytestmark = pytest.mark.slow      # starts node processes


def _bridge(procs, tmp_path, *extra):
    return procs(node_cmd("sim_bridge_node", "-p", "scenario:=roundabout", "-p", "require_nodes:=['']",
                          "-p", "camera_enabled:=false", "-p", "episodes:=1", "-p", "seed_start:=5",
                          "-p", f"results_json:={tmp_path / 'out.json'}", "-p", "diagnostics_period_s:=0.2",
                          *extra))


def _io(node):
    states, diags = [], []
    ss = codec.schema("/sim/ego/state")
    node.create_subscription(ss.msg_class(), ss.topic, lambda m: states.append(codec.decode_ego_state(m)),
                             ss.qos_profile())
    ds = codec.schema("/diagnostics")
    node.create_subscription(ds.msg_class(), ds.topic, lambda m: diags.extend(
        {kv.key: kv.value for kv in s.values} for s in m.status if s.name == "sim_bridge_node"), ds.qos_profile())
    os_ = codec.schema("/sim/objects")  # the bridge starts once its data outputs have a reader
    node.create_subscription(os_.msg_class(), os_.topic, lambda m: None, os_.qos_profile())
    cs = codec.schema("/control/command")
    pub = node.create_publisher(cs.msg_class(), cs.topic, cs.qos_profile())
    return states, diags, pub


def test_synchronous_bridge_waits_retries_and_faults(procs, rclpy_node, tmp_path):
    node = rclpy_node
    states, diags, pub = _io(node)
    p = _bridge(procs, tmp_path, "-p", "sync_timeout_s:=1.0", "-p", "sync_fault_s:=3.5", "-p", "time_limit_s:=0.5")
    assert spin_until(node, lambda: len(states) >= 1, 60), "no frame 0"
    spin_until(node, lambda: False, 0.4)
    assert len(states) == 1, "the bridge stepped without a command"     # it waits
    go = np.array([0.0, 1.0, 0.0, 0.0])
    bad = codec.encode_command(states[0].stamp_ns, go)
    bad.header.frame_id = "map"                                           # wrong frame: rejected
    pub.publish(bad)
    spin_until(node, lambda: False, 0.3)
    assert len(states) == 1
    pub.publish(codec.encode_command(states[0].stamp_ns, go))            # frame 0 answered
    assert spin_until(node, lambda: len(states) >= 2, 10)
    assert states[1].frame == 1 and states[1].t > states[0].t
    # frame 1 is never answered: it is published again every second, time never advances, and
    # after 3.5 s the episode ends with outcome fault (counted, never a success)
    assert spin_until(node, lambda: p.poll() is not None, 60), "bridge did not finish the episode"
    assert p.returncode == 0
    assert len(states) >= 4 and {s.frame for s in states[1:]} == {1}, "the bridge stepped without a command"
    rec = json.loads((tmp_path / "out.json").read_text())
    assert rec["episodes_detail"][0]["outcome"] == "fault" and rec["fault_rate"] == 1.0
    assert rec["success_rate"] == 0.0 and rec["graph"]["faults"] == 1 and rec["graph"]["sync_timeouts"] >= 3
    assert rec["graph"]["rejected_commands"] == 1
    assert any(d.get("watchdog/command", "").startswith("ERROR") for d in diags)
    assert any(d.get("rejected//control/command") == "1" for d in diags)


def test_a_bridge_that_faults_exits_for_a_fresh_one_that_resumes_the_run(procs, rclpy_node, tmp_path):
    """fault_exit: after its `fault` episode the bridge writes the record so far (incomplete, with
    the run's run_id) and exits with FAULT_RESTART_EXIT; a bridge of another run refuses to resume
    it (the record untouched); a fresh bridge of the same run with `resume` drives the next episode
    and completes the record, its counters carried on."""
    from stgat_hrl_ros.ros.node import FAULT_RESTART_EXIT

    node = rclpy_node
    states, diags, pub = _io(node)
    out = tmp_path / "out.json"
    run = ("-p", "episodes:=2", "-p", "run_id:=run-a", "-p", "time_limit_s:=0.5", "-p", "sync_timeout_s:=1.0",
           "-p", "sync_fault_s:=2.0", "-p", "fault_exit:=true")
    p = _bridge(procs, tmp_path, *run)
    assert spin_until(node, lambda: p.poll() is not None, 60), "the bridge did not end the unanswered episode"
    assert p.returncode == FAULT_RESTART_EXIT, p.stdout.read().decode()[-2000:]
    first = json.loads(out.read_text())
    assert first["incomplete"] is True and first["episodes_planned"] == 2
    assert [(d["seed"], d["outcome"]) for d in first["episodes_detail"]] == [(5, "fault")]
    assert first["graph"]["run_id"] == "run-a" and first["graph"]["faults"] == 1
    assert first["graph"]["sync_timeouts"] >= 1

    other = _bridge(procs, tmp_path, *run, "-p", "resume:=true", "-p", "run_id:=run-b")
    assert other.wait(timeout=60) == 1
    assert json.loads(out.read_text()) == first                        # nothing lost

    last_stamp = max(s.stamp_ns for s in states)
    states.clear()
    fresh = _bridge(procs, tmp_path, *run, "-p", "resume:=true")
    answered = set()
    go = np.array([0.0, 0.5, 0.0, 0.0])

    def answer():
        for s in list(states):
            if s.stamp_ns not in answered:
                answered.add(s.stamp_ns)
                pub.publish(codec.encode_command(s.stamp_ns, go))
        return fresh.poll() is not None

    assert spin_until(node, answer, 120), "the resumed bridge did not finish"
    assert fresh.returncode == 0, fresh.stdout.read().decode()[-2000:]
    assert {s.episode for s in states} == {1}                           # it went on at episode 2
    # on the run clock of the bridge before it: to stage nodes that kept running it is the next
    # episode, not a restart whose first stamps they would take for late duplicates
    assert min(s.stamp_ns for s in states) > last_stamp
    rec = json.loads(out.read_text())
    assert "incomplete" not in rec and rec["episodes"] == 2
    assert [d["seed"] for d in rec["episodes_detail"]] == [5, 6] and rec["episodes_detail"][0] == \
        first["episodes_detail"][0]
    assert rec["episodes_detail"][1]["outcome"] != "fault" and rec["graph"]["faults"] == 1
    assert rec["graph"]["sync_timeouts"] >= first["graph"]["sync_timeouts"] and len(rec["graph"]["episodes"]) == 2
    assert set(rec["graph"]["command_sha256"]) == {"5", "6"}


def test_real_time_bridge_steps_on_the_wall_clock(procs, rclpy_node, tmp_path):
    """The stack engages on its answer to frame 0 (the world waits for it); from then on the bridge
    steps on the wall clock whether or not commands come, under the command watchdog."""
    node = rclpy_node
    states, diags, pub = _io(node)
    p = _bridge(procs, tmp_path, "-p", "mode:=real_time", "-p", "time_limit_s:=2.0", "-p", "real_time_factor:=2.0")
    assert spin_until(node, lambda: len(states) >= 1, 60), "no frame 0"
    spin_until(node, lambda: False, 0.6)
    assert len(states) == 1, "the bridge ran its clock before the stack engaged"
    pub.publish(codec.encode_command(states[0].stamp_ns, np.array([0.0, 0.0, 0.5, 0.0])))   # frame 0: brake
    assert spin_until(node, lambda: p.poll() is not None, 60), "bridge did not finish"
    assert p.returncode == 0
    rec = json.loads((tmp_path / "out.json").read_text())
    assert rec["mode"] == "real_time" and rec["episodes_detail"][0]["steps"] == 20
    assert rec["graph"]["late_commands"] == 19                        # nobody answered; it did not wait
    # frame 0's command is fresh for one more frame, then the watchdog holds the brake: one take-over
    assert rec["graph"]["takeovers"] == 1 and rec["graph"]["takeover_frames"] == 18
    v = EGO_FIELDS.index("speed")
    assert max(s.ego[v] for s in states) <= states[0].ego[v] + 1e-9


def _in_process_digest(scenario, seed, time_limit):
    """The in-process episode of the policy params/<scenario>.yaml runs (config.DEFAULT_POLICY)."""
    from stgat_hrl_ros.config import DEFAULT_POLICY
    from stgat_hrl_ros.drivers.registry import make_driver
    from stgat_hrl_ros.sim import make_env

    return command_digest(make_env(scenario, time_limit_s=time_limit), make_driver(DEFAULT_POLICY, scenario=scenario),
                          seed)[0]


def test_stage_nodes_survive_a_bridge_restart(procs, tmp_path):
    """`ros2 run` style, on the parameter file alone: the stage nodes keep running while the bridge
    is started twice; both runs (the second's clock starts again at 1 s) reproduce the in-process
    episode of the file's policy (gat-hrl), so params/*.yaml runs what `stgat-hrl evaluate` does."""
    from stgat_hrl_ros.config import STAGE_NODES, share_dir
    from stgat_hrl_ros.ros.launcher import stop_process

    params = str(share_dir("params") / "fiveway.yaml")
    for n in STAGE_NODES:
        procs(node_cmd(n, "--params-file", params))
    for run, seed in enumerate((21, 22)):
        out = tmp_path / f"run{run}.json"
        b = procs(node_cmd("sim_bridge_node", "--params-file", params, "-p", "time_limit_s:=3.0",
                           "-p", f"seed_start:={seed}", "-p", "camera_enabled:=false", "-p", f"results_json:={out}"))
        try:
            b.wait(timeout=120)
        finally:
            stop_process(b)
        assert b.returncode == 0, b.stdout.read().decode()[-3000:]
        rec = json.loads(out.read_text())
        assert rec["graph"]["sync_timeouts"] == 0
        assert rec["graph"]["command_sha256"][str(seed)] == _in_process_digest("fiveway", seed, 3.0), f"run {run}"
