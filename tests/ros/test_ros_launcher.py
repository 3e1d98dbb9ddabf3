"""The launcher restarts a node that dies (counted), the controller brakes while its inputs are
stale, and Ctrl-C stops every node process."""
import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest
from ros_helpers import command_digest, launch_lines, spin_until, started_pids  # noqa: E402

from stgat_hrl_ros.ros import codecs as codec
from stgat_hrl_ros.ros.launcher import stop_process


def _launch(tmp_path, episodes, time_limit):
    return launch_lines(tmp_path, f"sim_bridge_node:\n  ros__parameters:\n    time_limit_s: {time_limit}\n"
                        "controller_node:\n  ros__parameters:\n    stale_wall_timeout_s: 0.3\n"
                        "    diagnostics_period_s: 0.3\n", "--episodes", str(episodes), "--seed-start", "11")


_pids = started_pids


def _standbys(lines):
    """{node: pid} of the warm standbys the launcher reported, the newest last."""
    import re

    out = {}
    for ln in list(lines):
        if "warm standby" in ln:
            out.update({n: int(p) for n, p in re.findall(r"(\w+_node) \(pid (\d+)\)", ln)})
    return out


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.slow
def test_a_warm_standby_takes_over_a_dead_node(tmp_path, rclpy_node):
    """--warm-standby: the controller killed mid-run is replaced by the standby process that was
    waiting outside ROS (its pid), a new standby waits behind it, the run completes, the record
    counts the take-over, and no process outlives the run. Mutation check: without the standby's
    take-over a new process is started instead (another pid) and the test fails."""
    node = rclpy_node
    status = []
    ss = codec.schema("/sim/status")
    node.create_subscription(ss.msg_class(), ss.topic, lambda m: status.append(codec.decode_status(m)),
                             ss.qos_profile())
    p, lines = launch_lines(tmp_path, "sim_bridge_node:\n  ros__parameters:\n    time_limit_s: 8.0\n",
                            "--episodes", "2", "--seed-start", "11", "--warm-standby")
    try:
        assert spin_until(node, lambda: len(status) > 20 and _pids(lines) and len(_standbys(lines)) == 5, 180), \
            "".join(lines)[-3000:]
        first = _standbys(lines)
        assert set(first) == set(_pids(lines)) - {"sim_bridge_node"}
        assert not set(first.values()) & set(_pids(lines).values())
        os.kill(_pids(lines)["controller_node"], signal.SIGKILL)
        assert spin_until(node, lambda: "from its warm standby" in "".join(lines), 60), "".join(lines)[-3000:]
        assert _pids(lines)["controller_node"] == first["controller_node"]       # the standby took over
        assert spin_until(node, lambda: _standbys(lines)["controller_node"] != first["controller_node"], 30)
        behind = _standbys(lines)["controller_node"]
        assert spin_until(node, lambda: p.poll() is not None, 300), "the run did not end"
    finally:
        stop_process(p, timeout=20)
    assert p.returncode == 0, "".join(lines)[-3000:]
    rec = json.loads((tmp_path / "out.json").read_text())
    assert rec["episodes"] == 2
    assert rec["graph"]["restarts"]["controller_node"] == 1
    assert rec["graph"]["standby_restarts"]["controller_node"] == 1
    time.sleep(1.0)
    assert not [pid for pid in list(first.values()) + [behind] if _alive(pid)]


@pytest.mark.slow
def test_dead_node_is_restarted_and_controller_brakes_meanwhile(tmp_path, rclpy_node):
    node = rclpy_node
    diags, status = [], []
    ds = codec.schema("/diagnostics")
    node.create_subscription(ds.msg_class(), ds.topic, lambda m: diags.extend(
        {kv.key: kv.value for kv in s.values} | {"_name": s.name} for s in m.status), ds.qos_profile())
    ss = codec.schema("/sim/status")
    node.create_subscription(ss.msg_class(), ss.topic, lambda m: status.append(codec.decode_status(m)),
                             ss.qos_profile())
    p, lines = _launch(tmp_path, episodes=1, time_limit=12.0)
    try:
        assert spin_until(node, lambda: len(status) > 20 and _pids(lines), 120), lines
        planner = _pids(lines)["planner_node"]
        os.kill(planner, signal.SIGKILL)  # this pid only: the launcher's child
        assert spin_until(node, lambda: p.poll() is not None, 150), lines
    finally:
        stop_process(p)
    assert p.returncode == 0, "".join(lines)
    text = "".join(lines)
    assert "planner_node died (exit -9); restart 1/3" in text
    stale = [int(d.get("stale_brakes", 0)) for d in diags if d["_name"] == "controller_node"]
    assert max(stale) >= 1, "controller did not brake while the planner was down"
    rec = json.loads((tmp_path / "out.json").read_text())
    assert rec["episodes"] == 1 and rec["episodes_detail"][0]["seed"] == 11
    assert rec["time_limit_s"] == 12.0      # a given limit is recorded, as in-process


@pytest.mark.slow
def test_ctrl_c_stops_every_node(tmp_path):
    p, lines = _launch(tmp_path, episodes=50, time_limit=60.0)
    try:
        end = time.monotonic() + 60
        while not _pids(lines) and time.monotonic() < end:
            time.sleep(0.2)
        pids = _pids(lines)
        assert len(pids) == 6, lines
        time.sleep(3.0)
        os.killpg(p.pid, signal.SIGINT)   # what a terminal's Ctrl-C sends to the launcher
        rc = p.wait(timeout=60)
    finally:
        stop_process(p)
    assert rc == 130, "".join(lines)
    time.sleep(0.5)
    for n, pid in pids.items():
        try:
            os.kill(pid, 0)
            alive = True
        except ProcessLookupError:
            alive = False
        assert not alive, f"{n} (pid {pid}) still running"
    assert not (tmp_path / "out.json").exists()


@pytest.mark.slow
def test_container_layout_reproduces_the_in_process_episode(tmp_path, rclpy_node):
    """--container: the five stage nodes in one process (LocalBus between them), same results bit
    for bit (with the loop's busy poll on), and an outside subscriber still receives the
    in-process topics on DDS."""
    from stgat_hrl_ros.drivers.classical import ClassicalStack
    from stgat_hrl_ros.sim import make_env

    watched = ("/perception/graph", "/prediction/trajectories", "/planning/trajectory/points",
               "/planning/trajectory", "/risk/assessment", "/control/command")
    got = {t: set() for t in watched}
    for t in watched:
        sch = codec.schema(t)
        rclpy_node.create_subscription(sch.msg_class(), t, lambda m, _t=t: got[_t].add(codec.header_ns(m)),
                                       sch.qos_profile())
    over = tmp_path / "over.yaml"
    # settle_s: a synchronous 6 s episode takes < 1 s of wall time; give the observer's discovery time
    over.write_text("sim_bridge_node:\n  ros__parameters:\n    time_limit_s: 6.0\n    settle_s: 3.0\n")
    cmd = [sys.executable, "-m", "stgat_hrl_ros.ros.launcher", "--scenario", "fiveway", "--policy", "classical",
           "--episodes", "1", "--seed-start", "11", "--json", str(tmp_path / "c.json"), "--params-file", str(over), "--no-camera",
           "--container", "--busy-poll-us", "3000"]   # polling the wait set must not change a bit
    p = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    threading.Thread(target=lambda: lines.extend(iter(p.stdout.readline, "")), daemon=True).start()
    try:
        spin_until(rclpy_node, lambda: p.poll() is not None, 180)
        spin_until(rclpy_node, lambda: False, 0.3)
    finally:
        stop_process(p)  # SIGINT to its group: the launcher stops its nodes
    out = "".join(lines)
    assert p.returncode == 0, out[-3000:]
    assert "stage_container (pid" in out
    rec = json.loads((tmp_path / "c.json").read_text())
    digest, outcome, _, steps = command_digest(make_env("fiveway", time_limit_s=6.0), ClassicalStack(scenario="fiveway"), 11)
    assert rec["graph"]["command_sha256"]["11"] == digest
    assert rec["episodes_detail"][0]["outcome"] == outcome
    for t in watched:   # every frame's message of every in-process topic reached the outside observer
        assert len(got[t]) >= 0.95 * steps, (t, len(got[t]), steps)


_CLOCKS = """
import rclpy
from stgat_hrl_ros.config import STAGE_NODES
from stgat_hrl_ros.ros.nodes.container import _factories
from stgat_hrl_ros.ros.transport import enable_local_bus
from stgat_hrl_ros.ros.dataloop import data_loop
rclpy.init(args=["x", "--ros-args", "-p", "use_sim_time:=true"])
enable_local_bus()
nodes = [_factories()[n]() for n in STAGE_NODES]
loop = data_loop()
subs = [s for s in loop.subscriptions if s.topic_name == "/clock"]
hidden = [s for n in nodes for s in n.subscriptions if s.topic_name == "/clock"]   # left to an executor
from rosgraph_msgs.msg import Clock
src = rclpy.create_node("clock_src")
pub = src.create_publisher(Clock, "/clock", 10)
import time
end = time.monotonic() + 20
while time.monotonic() < end and any(n.get_clock().now().nanoseconds != 42_000_000_000 for n in nodes):
    pub.publish(Clock(clock=rclpy.time.Time(seconds=42).to_msg()))
    loop.spin_once(0.05)
print("CLOCK_SUBS", len(subs), "EXECUTOR_SUBS", len(hidden),
      "AT_42", sum(n.get_clock().now().nanoseconds == 42_000_000_000 for n in nodes))
"""


@pytest.mark.slow
def test_container_nodes_share_one_clock_subscription():
    """Five sim-time nodes in one process take /clock once (LocalBus.share_clock), in the data
    loop (no executor sees a /clock subscription), and every node's clock follows it."""
    out = subprocess.run([sys.executable, "-c", _CLOCKS], capture_output=True, text=True, timeout=120)
    assert "CLOCK_SUBS 1 EXECUTOR_SUBS 0 AT_42 5" in out.stdout, out.stdout + out.stderr[-2000:]


def test_busy_poll_option_reaches_every_stage_node_and_only_them(tmp_path):
    import pytest
    import yaml

    from stgat_hrl_ros.config import STAGE_NODES as STAGES
    from stgat_hrl_ros.ros.launcher import GraphLauncher

    def params(**kw):
        lau = GraphLauncher("roundabout", 1, 0, str(tmp_path / "x.json"), verbose=False, **kw)
        return {k.split("/")[-1]: v for k, v in yaml.safe_load(open(lau._override_file())).items()}

    doc = params(busy_poll_us=3000, container=True)
    assert all(doc[n]["ros__parameters"]["busy_poll_us"] == 3000 for n in STAGES)
    assert "busy_poll_us" not in doc["sim_bridge_node"]["ros__parameters"]
    default = params()                                   # default: the parameter files' value (0)
    assert all("busy_poll_us" not in default.get(n, {}).get("ros__parameters", {}) for n in STAGES)
    with pytest.raises(ValueError, match="busy_poll_us"):
        params(busy_poll_us=-1)


def test_fov_option_reaches_perception_and_the_record(tmp_path):
    import pytest
    import yaml

    from stgat_hrl_ros.ros.launcher import GraphLauncher

    def params(**kw):
        lau = GraphLauncher("fiveway", 1, 0, str(tmp_path / "x.json"), verbose=False, **kw)
        return {k.split("/")[-1]: v for k, v in yaml.safe_load(open(lau._override_file())).items()}

    doc = params(fov_deg=150.0)
    assert doc["perception_node"]["ros__parameters"]["fov_deg"] == 150.0
    assert doc["sim_bridge_node"]["ros__parameters"]["fov_deg"] == 150.0   # recorded by the bridge
    default = params()                                     # default: the parameter files' 90
    assert "fov_deg" not in default["perception_node"]["ros__parameters"]
    with pytest.raises(ValueError, match="front camera"):
        params(fov_deg=150.0, sensor="surround")
    with pytest.raises(ValueError, match="fov_deg must be in"):
        params(fov_deg=0.0)


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT"])
def test_sigterm_to_a_tool_stops_the_process_groups_it_started(tmp_path, sig):
    """A bench killed with SIGTERM (or interrupted with SIGINT) runs its `finally` blocks: the child
    in a session of its own (a shard, a launcher) is stopped, not left driving. The tool is started
    with SIGINT ignored, as a `cmd &` job of a script inherits it: it must take SIGINT all the same
    (mutation: without interrupt_on_stop_signals' SIGINT handler the SIGINT case hangs)."""
    pidfile = tmp_path / "child.pid"
    script = (
        "import subprocess, sys, time\n"
        "from stgat_hrl_ros.ros.launcher import interrupt_on_stop_signals, stop_process\n"
        "interrupt_on_stop_signals()\n"
        "c = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(120)'], start_new_session=True)\n"
        f"open({str(pidfile)!r}, 'w').write(str(c.pid))\n"
        "try:\n"
        "    c.wait()\n"
        "finally:\n"
        "    stop_process(c, timeout=5)\n")
    tool = subprocess.Popen([sys.executable, "-c", script],
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    deadline = time.monotonic() + 30
    while not (pidfile.is_file() and pidfile.read_text()) and time.monotonic() < deadline:
        time.sleep(0.05)
    child = int(pidfile.read_text())
    tool.send_signal(getattr(signal, sig))
    try:
        assert tool.wait(timeout=20) != 0
    finally:
        if tool.poll() is None:
            tool.kill()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        os.killpg(child, signal.SIGKILL)
        raise AssertionError("the tool's child outlived the SIGTERM")


def test_stop_processes_stops_a_process_that_leads_no_process_group():
    """A node started in another's process group (as a launch parent's children share its group):
    the group signal finds no group of its pid, so it is signalled alone, and SIGKILLed when it
    ignores SIGINT (mutation: with the group signal only, the wait for it hangs)."""
    from stgat_hrl_ros.ros.launcher import stop_processes
    child = subprocess.Popen([sys.executable, "-c", "import signal, time; "
                              "signal.signal(signal.SIGINT, signal.SIG_IGN); print('ready', flush=True); "
                              "time.sleep(120)"], stdout=subprocess.PIPE, text=True)   # in this test's group
    try:
        assert child.stdout.readline().strip() == "ready"
        t = threading.Thread(target=stop_processes, args=([child],), kwargs={"timeout": 0.5}, daemon=True)
        t.start()
        t.join(timeout=20)
        assert not t.is_alive(), "stop_processes hung on a process that leads no group"
        assert child.returncode == -signal.SIGKILL
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()


def test_shutdown_stops_the_bridge_first_the_stage_nodes_together_and_the_recorder_last(monkeypatch):
    """One stop timeout for all stage nodes and standbys, not one each; the bridge stops producing
    frames before them, the bag recorder takes what they publish until they are gone."""
    from stgat_hrl_ros.config import BRIDGE_NODE, STAGE_NODES
    from stgat_hrl_ros.ros import launcher

    class _Standby:
        class stdin:                       # noqa: N801 -- stands in for a pipe
            closed = False

            @classmethod
            def close(cls):
                cls.closed = True

    calls = []
    monkeypatch.setattr(launcher, "stop_process", lambda p, timeout=5.0: calls.append([p]))
    monkeypatch.setattr(launcher, "stop_processes", lambda ps, timeout=5.0: calls.append(list(ps)))
    lau = launcher.GraphLauncher("roundabout", 1, 0, None, verbose=False, warm_standby=True)
    lau.procs = {launcher.RECORDER: "recorder", **{n: n for n in STAGE_NODES}, BRIDGE_NODE: "bridge"}
    sb = _Standby()
    lau.standbys = {STAGE_NODES[0]: sb}
    lau.shutdown()
    assert calls[0] == ["bridge"]
    assert len(calls) == 3 and set(calls[1]) == set(STAGE_NODES) | {sb}
    assert calls[2] == ["recorder"]
    assert sb.stdin.closed and lau.standbys == {}


def test_the_launchers_response_flags_reach_risk_node_and_controller_node(tmp_path):
    """stgat-hrl-launch --risk-response on [--aeb-hold off]: the response's anomaly guard in risk_node
    and its AEB hold in controller_node, or the guard without the hold."""
    from stgat_hrl_ros.ros.launcher import GraphLauncher, build_parser, launch_options

    def nodes(*flags):
        args = build_parser().parse_args(["--scenario", "fiveway", *flags])
        opts = launch_options(args.risk_response, args.aeb_hold)
        table = GraphLauncher("fiveway", 1, 0, str(tmp_path / "x.json"), verbose=False, options=opts).table()
        return opts, {s.name: s.parameters for s in table}

    opts, n = nodes("--risk-response", "on")
    assert opts == {"risk_response": True}
    assert n["risk_node"]["anomaly"]["enabled"] is True and n["controller_node"]["wcsac"]["aeb_hold_queue"] is True
    opts, n = nodes("--risk-response", "on", "--aeb-hold", "off")
    assert opts == {"risk_response": True, "aeb_hold": "off"}
    assert n["risk_node"]["anomaly"]["enabled"] is True and n["controller_node"]["wcsac"]["aeb_hold_s"] == 0.0
    assert nodes()[0] is None and nodes()[1]["controller_node"]["wcsac"]["aeb_hold_s"] == 0.0
