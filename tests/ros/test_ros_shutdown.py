"""Clean shutdown: SIGINT / SIGTERM to a running graph's process group (what a launch
parent does), to each node alone, and to the container, exits with code 0 and no traceback; an
interrupted stgat-hrl-launch leaves the record of the finished episodes, marked incomplete."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest
from ros_helpers import launch_lines, node_cmd, spin_until

from stgat_hrl_ros.config import NODES, STAGE_NODES
from stgat_hrl_ros.ros import codecs as codec
from stgat_hrl_ros.ros.launcher import stop_process

pytestmark = pytest.mark.slow      # starts the node graph

BRIDGE = ("-p", "scenario:=fiveway", "-p", "camera_enabled:=false", "-p", "episodes:=100",
          "-p", "time_limit_s:=60.0")


def _start_graph(rclpy_node, group: bool, container: bool = False):
    """The six nodes (classical stages), in one process group (group) or each in its own session;
    returns ({name: process}) once the bridge is stepping frames."""
    status = []
    ss = codec.schema("/sim/status")
    sub = rclpy_node.create_subscription(ss.msg_class(), ss.topic, lambda m: status.append(1), ss.qos_profile())
    procs, pgid = {}, None
    units = [("stage_container", [sys.executable, "-m", "stgat_hrl_ros.ros.nodes.container", *STAGE_NODES])] \
        if container else [(n, node_cmd(n)) for n in STAGE_NODES]
    units.append(("sim_bridge_node", node_cmd("sim_bridge_node", *BRIDGE)))
    for name, cmd in units:
        # group: one new process group (in the test's session), as a launch parent's children share its group
        kw = {"process_group": pgid or 0} if group else {"start_new_session": True}
        p = subprocess.Popen(cmd, env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, **kw)
        pgid = pgid or p.pid
        procs[name] = p
    try:
        assert spin_until(rclpy_node, lambda: len(status) > 10, 180), "the graph did not start stepping"
    except AssertionError:
        for p in procs.values():
            stop_process(p)
        raise
    finally:
        rclpy_node.destroy_subscription(sub)
    return procs, pgid


def _check_exits(procs, timeout=60):
    bad = []
    for name, p in procs.items():
        try:
            rc = p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            stop_process(p)
            rc = "hung"
        out = p.stdout.read().decode(errors="replace")
        if rc != 0 or "Traceback" in out:
            bad.append((name, rc, out[-2500:]))
    # each failing node's output in full (a repr of the list would be cut where the traceback is)
    assert not bad, "\n".join(f"--- {name}: exit {rc}\n{out}" for name, rc, out in bad)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_to_the_process_group_stops_every_node_cleanly(rclpy_node, sig):
    procs, pgid = _start_graph(rclpy_node, group=True)
    time.sleep(1.0)
    os.killpg(pgid, sig)              # what ros2 launch / a terminal's Ctrl-C does
    time.sleep(0.3)
    os.killpg(pgid, sig)              # and again, while the nodes tear down (launch escalation)
    _check_exits(procs)


def test_sigint_to_each_node_alone_and_the_container(rclpy_node):
    procs, _ = _start_graph(rclpy_node, group=False)
    for i, name in enumerate(NODES):      # the stage nodes, then the bridge
        os.killpg(procs[name].pid, signal.SIGINT if i % 2 == 0 else signal.SIGTERM)
        _check_exits({name: procs[name]})
    procs, _ = _start_graph(rclpy_node, group=False, container=True)
    for name in ("stage_container", "sim_bridge_node"):
        os.killpg(procs[name].pid, signal.SIGINT)
        _check_exits({name: procs[name]})


def test_interrupted_launcher_writes_the_finished_episodes_marked_incomplete(tmp_path, rclpy_node):
    status = []
    ss = codec.schema("/sim/status")
    rclpy_node.create_subscription(ss.msg_class(), ss.topic, lambda m: status.append(codec.decode_status(m)),
                                   ss.qos_profile())
    p, lines = launch_lines(tmp_path, "sim_bridge_node:\n  ros__parameters:\n    time_limit_s: 1.0\n",
                            "--episodes", "500", "--seed-start", "11")
    try:
        assert spin_until(rclpy_node, lambda: any(s["episodes_done"] >= 2 for s in status), 240), lines
        os.killpg(p.pid, signal.SIGINT)
        rc = p.wait(timeout=60)
    finally:
        stop_process(p)
    assert rc == 130, "".join(lines)
    rec = json.loads((tmp_path / "out.json").read_text())
    assert rec["incomplete"] is True and rec["episodes_planned"] == 500 and 2 <= rec["episodes"] < 500
    assert [d["seed"] for d in rec["episodes_detail"]] == list(range(11, 11 + rec["episodes"]))
    for log in (tmp_path / "logs").glob("*.log"):
        assert "Traceback" not in log.read_text(), log.name


def _has_loaded(pid: int, lib: str) -> bool:
    try:
        with open(f"/proc/{pid}/maps") as f:
            return lib in f.read()
    except OSError:
        return False


@pytest.mark.parametrize("how", ["sigint", "eof"])
def test_a_warm_standby_stays_out_of_ros_until_told_and_stops_cleanly(rclpy_node, how):
    """A warm standby (ros/node.py STANDBY_ENV) is not on the graph while it waits; SIGINT or its
    supervisor closing stdin ends it with exit 0 and no traceback; "go" makes it the node."""
    from stgat_hrl_ros.ros.node import STANDBY_ENV, STANDBY_GO

    seen = set()
    ds = codec.schema("/diagnostics")
    sub = rclpy_node.create_subscription(ds.msg_class(), ds.topic, lambda m: seen.update(s.name for s in m.status),
                                         ds.qos_profile())
    env = dict(os.environ, **{STANDBY_ENV: "1"})
    try:
        waiting = subprocess.Popen(node_cmd("risk_node"), env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT, start_new_session=True)
        told = subprocess.Popen(node_cmd("planner_node"), env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, start_new_session=True)
        told.stdin.write(f"{STANDBY_GO}\n".encode())
        told.stdin.close()
        assert spin_until(rclpy_node, lambda: "planner_node" in seen, 120), "the told standby did not join"
        assert "risk_node" not in seen and waiting.poll() is None          # the other one still waits
        # signal it only once it waits: torch is loaded inside wait_as_standby's try; a SIGINT while the
        # interpreter still imports the node's modules is Python's default KeyboardInterrupt (-2)
        assert spin_until(rclpy_node, lambda: _has_loaded(waiting.pid, "libtorch"), 120), "the standby never reached its wait"
        if how == "sigint":
            os.killpg(waiting.pid, signal.SIGINT)
        else:
            waiting.stdin.close()
        assert waiting.wait(timeout=60) == 0
        out = waiting.stdout.read().decode(errors="replace")
        assert "Traceback" not in out, out
        assert "risk_node" not in seen
    finally:
        rclpy_node.destroy_subscription(sub)
        for p in (waiting, told):
            stop_process(p)


@pytest.mark.parametrize("delay_s", [0.2, 0.5, 1.5, 3.0])
def test_a_node_interrupted_before_it_joins_exits_cleanly(delay_s):
    """SIGINT or SIGTERM while a node process still imports its modules or waits as a standby (never
    on the graph): exit 0, no traceback (ros/nodes/__init__.py). Without its handlers a SIGINT there
    is Python's KeyboardInterrupt traceback and a SIGTERM kills the process (-15)."""
    from stgat_hrl_ros.ros.node import STANDBY_ENV

    for sig in (signal.SIGINT, signal.SIGTERM):
        p = subprocess.Popen(node_cmd("planner_node"), env=dict(os.environ, **{STANDBY_ENV: "1"}),
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             start_new_session=True)
        try:
            time.sleep(delay_s)
            os.killpg(p.pid, sig)
            rc = p.wait(timeout=60)
            out = p.stdout.read().decode(errors="replace")
        finally:
            stop_process(p)
        assert rc == 0 and "Traceback" not in out, (delay_s, sig, rc, out[-2000:])


def test_the_startup_handlers_are_a_node_process_s_only():
    """Importing the node modules into another program (a test, a tool) leaves its signal handlers alone."""
    import stgat_hrl_ros.ros.nodes as nodes

    assert not nodes._started_as_a_node() and nodes.STARTUP_HANDLERS == {}
    assert all(signal.getsignal(s) is not nodes._leave_before_joining for s in (signal.SIGINT, signal.SIGTERM))


_STOP_PROBE = """
import sys, threading, rclpy
from rclpy.node import Node
from stgat_hrl_ros.ros.node import run_nodes
def spin(node):
    if sys.argv[1] == "stopping":     # the context shut down a moment later, as by rclpy's signal thread
        threading.Timer(0.2, rclpy.shutdown).start()
    raise RuntimeError("Unable to convert call argument '0' to Python object")
print("rc", run_nodes([lambda: Node("stop_probe")], spin=spin), flush=True)
"""


@pytest.mark.parametrize("mode", ["stopping", "running"])
def test_an_rclpy_error_is_a_clean_stop_only_while_the_context_shuts_down(mode):
    """A SIGINT's KeyboardInterrupt raised inside an rclpy call (take_message) comes out as a
    RuntimeError, before rclpy's signal thread has shut the context down: run_nodes stops cleanly
    when the shutdown follows within its grace, and lets the error out when none comes."""
    p = subprocess.run([sys.executable, "-c", _STOP_PROBE, mode], env=dict(os.environ), capture_output=True,
                       text=True, timeout=60)
    if mode == "stopping":
        assert p.returncode == 0 and "rc 0" in p.stdout, p.stdout + p.stderr
    else:
        assert p.returncode != 0 and "RuntimeError: Unable to convert" in p.stderr, p.stdout + p.stderr
