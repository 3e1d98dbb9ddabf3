"""The watchdogs in real processes: the controller_node is killed (SIGKILL) during a
real-time run; the bridge's command watchdog must apply braking at the vehicle within 0.3 s of
sim time after the last valid command and report the take-over on /diagnostics. Mutation check:
with the bridge watchdog disabled (command_watchdog:=false) this test fails (the stale command
keeps being applied)."""
import json
import os
import signal

import pytest
from ros_helpers import launch_lines, spin_until  # noqa: E402
from ros_helpers import started_pids as _pids

from stgat_hrl_ros.core.types import EGO
from stgat_hrl_ros.ros import codecs as codec
from stgat_hrl_ros.ros.launcher import stop_process

pytestmark = pytest.mark.slow      # starts the node graph

DT = 0.1
RTF = 0.5   # real time at half speed: the 2-core test machines keep up with the graph


def _launch(tmp_path, *bridge_params, time_limit_s: float = 30.0):
    extra = "".join(f"    {kv}\n" for kv in bridge_params)
    return launch_lines(tmp_path, f"sim_bridge_node:\n  ros__parameters:\n    time_limit_s: {time_limit_s}\n"
                        f"    real_time_factor: {RTF}\n    diagnostics_period_s: 0.3\n{extra}",
                        "--episodes", "1", "--seed-start", "760000", "--mode", "real_time")


def test_bridge_brakes_within_0_3_s_sim_after_the_controller_dies(tmp_path, rclpy_node):
    node = rclpy_node
    states, cmds, diags = [], [], []
    ss = codec.schema("/sim/ego/state")
    node.create_subscription(ss.msg_class(), ss.topic, lambda m: states.append(codec.decode_ego_state(m)),
                             ss.qos_profile())
    cs = codec.schema("/control/command")
    node.create_subscription(cs.msg_class(), cs.topic, lambda m: cmds.append(codec.header_ns(m)), cs.qos_profile())
    ds = codec.schema("/diagnostics")
    node.create_subscription(ds.msg_class(), ds.topic, lambda m: diags.extend(
        {kv.key: kv.value for kv in s.values} for s in m.status if s.name == "sim_bridge_node"), ds.qos_profile())
    p, lines = _launch(tmp_path)
    try:
        # kill once the ego is under way (fast enough that braking shows in its speed)
        ok = spin_until(node, lambda: _pids(lines) and states and states[-1].t > 2.0
                        and states[-1].ego[EGO["speed"]] > 1.5 and len(cmds) > 10, 240)
        assert ok, ("the ego never got under way", "".join(lines)[-3000:])
        os.kill(_pids(lines)["controller_node"], signal.SIGKILL)   # this pid only: the launcher's child
        n_kill = len(states)
        assert spin_until(node, lambda: len(states) > n_kill + 8, 60)
        spin_until(node, lambda: any(d.get("watchdog/command", "").startswith("ERROR") for d in diags), 10)
    finally:
        stop_process(p, timeout=20)
    by_stamp = {s.stamp_ns: s for s in states}
    base = states[-1].stamp_ns - round(states[-1].t * 1e9)
    # the last valid command before the gap the kill made (the restarted controller answers later frames)
    kill_ns = states[n_kill - 1].stamp_ns
    answered = sorted(c for c in set(cmds) if c in by_stamp and c >= kill_ns - 10**9)
    # the widest gap is the kill's (a restarted node takes seconds; the test's own subscriber can miss
    # a single command, which leaves a gap of two frames)
    gaps = [(b - a, a) for a, b in zip(answered, answered[1:])]
    last_ns = max(gaps)[1] if gaps and max(gaps)[0] > 1.5 * DT * 1e9 else answered[-1]
    t_last = (last_ns - base) / 1e9     # sim time of the last valid command's frame
    after = [s for s in states if s.t > t_last + 1e-6]
    # the frame at which braking must be in force: 0.3 s after the last valid command, at the latest
    k = next((i for i, s in enumerate(after) if s.t >= t_last + 0.3 - 1e-6), None)
    assert k is not None and k + 1 < len(after), ("the episode ended within 0.3 s of the last command", t_last,
                                                  [(s.t, s.ego[EGO["speed"]]) for s in after], "".join(lines)[-2000:])
    nxt = after[k + 1]        # the state that frame's command produced
    v0 = after[k].ego[EGO["speed"]]
    # at least the comfortable MRM rate (3 m/s^2) over that frame, or already at rest
    assert v0 < 0.1 or nxt.ego[EGO["speed"]] - v0 <= -2.5 * DT, (t_last, [(s.t, s.ego[EGO["speed"]])
                                                                          for s in after[:k + 3]])
    # the ego did not speed up after the last valid command (a stale throttle is cut after one frame)
    v_last = by_stamp[last_ns].ego[EGO["speed"]]
    assert max(s.ego[EGO["speed"]] for s in after[: k + 2]) <= v_last + 1.0
    taken = [d for d in diags if d.get("watchdog/command", "").startswith("ERROR")]
    assert taken, "the take-over was not reported on /diagnostics"
    assert int(taken[-1]["takeovers"]) >= 1 and float(taken[-1]["last_takeover_gap_s"]) <= 0.3 + 1e-6
    if (tmp_path / "out.json").is_file():      # interrupted: the record is the incomplete one
        rec = json.loads((tmp_path / "out.json").read_text())
        assert rec["graph"]["takeovers"] >= 1


def test_a_frozen_bridge_resumes_at_its_pace_without_a_burst(tmp_path, rclpy_node):
    """SIGSTOP the bridge (the simulator) for 1.5 s wall: the world stood still, so after SIGCONT the
    frames come at the real-time pace again (no burst of the missed ones, which would step the car
    ahead of its commands and make the watchdog take over), counted as tick_overruns. Mutation
    check: without the re-anchoring in GraphDriver.act the frames burst (the gaps fail)."""
    import time

    node = rclpy_node
    got = []       # (wall, t)
    ss = codec.schema("/sim/ego/state")
    node.create_subscription(ss.msg_class(), ss.topic, lambda m: got.append((time.monotonic(),
                                                                             codec.decode_ego_state(m).t)),
                             ss.qos_profile())
    p, lines = _launch(tmp_path, time_limit_s=8.0)
    try:
        assert spin_until(node, lambda: _pids(lines) and got and got[-1][1] > 2.0, 240), "".join(lines)[-3000:]
        pid = _pids(lines)["sim_bridge_node"]
        os.kill(pid, signal.SIGSTOP)
        spin_until(node, lambda: False, 1.5)
        n = len(got)
        os.kill(pid, signal.SIGCONT)
        assert spin_until(node, lambda: len(got) > n + 6, 30)
        assert spin_until(node, lambda: p.poll() is not None, 120), "the run did not end"
    finally:
        stop_process(p, timeout=20)
    gaps = [b[0] - a[0] for a, b in zip(got[n:n + 7], got[n + 1:n + 7])]
    assert min(gaps) > 0.5 * DT / RTF, gaps          # the real-time pace (period 0.2 s wall), not a burst
    rec = json.loads((tmp_path / "out.json").read_text())
    assert rec["graph"]["tick_overruns"] >= 1, rec["graph"]
    # the graph answers again at once: a take-over (if the first commands after the stall come late
    # on a loaded machine) is handed back within a second of sim time, not held
    events = [ev for g in rec["graph"]["episodes"] for ev in g["takeover_events"]]
    assert all(ev["handback_t"] is not None and ev["handback_t"] - ev["t"] <= 1.0 for ev in events), events


def test_a_take_over_that_lasts_ends_the_episode_as_fault(tmp_path, rclpy_node):
    """The controller hangs (SIGSTOP, never continued: alive and silent) for longer than
    realtime_fault_s of sim time: the bridge ends the episode with outcome `fault` instead of
    holding a stopped car until the time limit, and exits; the launcher replaces the whole graph
    (the hung controller included, which no death check would catch) and a fresh bridge resumes
    the run; the new controller drives the next episode, and the record is whole. Mutation checks:
    without the fault limit the first episode runs to its timeout; without fault_exit no bridge
    restart; a fresh bridge alone (stage units kept) faults the second episode too."""
    node = rclpy_node
    diags = []
    ds = codec.schema("/diagnostics")
    node.create_subscription(ds.msg_class(), ds.topic, lambda m: diags.extend(
        {kv.key: kv.value for kv in s.values} for s in m.status if s.name == "sim_bridge_node"), ds.qos_profile())
    states = []
    ss = codec.schema("/sim/ego/state")
    node.create_subscription(ss.msg_class(), ss.topic, lambda m: states.append(codec.decode_ego_state(m)),
                             ss.qos_profile())
    p, lines = launch_lines(tmp_path, f"sim_bridge_node:\n  ros__parameters:\n    time_limit_s: 8.0\n"
                            f"    real_time_factor: {RTF}\n    diagnostics_period_s: 0.3\n"
                            f"    realtime_fault_s: 1.5\n", "--episodes", "2", "--seed-start", "760000",
                            "--mode", "real_time")
    pid = None
    try:
        assert spin_until(node, lambda: _pids(lines) and states and states[-1].t > 1.0, 240), "".join(lines)[-3000:]
        pid = _pids(lines)["controller_node"]
        os.kill(pid, signal.SIGSTOP)
        assert spin_until(node, lambda: p.poll() is not None, 180), "the run did not end"
        with pytest.raises(ProcessLookupError):     # the launcher stopped the hung process
            os.kill(pid, 0)
    finally:
        if pid is not None:
            try:
                os.kill(pid, signal.SIGCONT)
            except ProcessLookupError:
                pass
        stop_process(p, timeout=20)
    rec = json.loads((tmp_path / "out.json").read_text())
    first, second = rec["episodes_detail"]
    assert first["outcome"] == "fault" and first["sim_time_s"] < 8.0, first
    assert rec["graph"]["faults"] == 1, rec["graph"]
    assert second["outcome"] != "fault"
    assert rec["graph"]["restarts"]["sim_bridge_node"] == 1 and "incomplete" not in rec, rec["graph"]["restarts"]
    assert rec["graph"]["restarts"]["controller_node"] == 1, rec["graph"]["restarts"]   # the graph replaced
    assert len(rec["graph"]["episodes"]) == 2
    ev = rec["graph"]["episodes"][1]
    assert ev["takeover_frames"] < 0.5 * second["steps"], ev       # driven again, not held
