"""Fault injection as a benchmark (`stgat-hrl bench faults`).

The graph (stgat-hrl-launch, real-time mode) drives its episodes back to back while this process
injects faults into its nodes, one at a time, in a fixed rotation (`ROTATION`): every stage node is
killed (SIGKILL; the launcher restarts it, and the restarted node rejoins the running episode) and
frozen (SIGSTOP, then SIGCONT after 1-3 s of wall time); the bridge is frozen (it is the simulator:
a killed bridge ends the run, see `bridge_kill`). An episode's first fault comes at a sim time drawn
from `first` (numpy rng seeded with the episode's seed), each further one a drawn `gap` of sim time
after the graph has recovered from the previous one -- every node has published /diagnostics since
the fault ended (for a kill: since the launcher printed the restart) with all its watchdogs OK,
and the bridge's command watchdog has handed control back. So an episode takes as many faults
as it lasts, each on a recovered graph.

The work is split over `jobs` shards, each its own launcher in its own ROS domain (LOCALHOST
discovery) with its own observer, a contiguous block of seeds and an equal share of the rotation;
a shard stops its launcher once its share is injected and that episode has ended. A real-time
graph takes about a fifth of a core (results/soak/), so a 2-core machine runs several.

Braking is read off the ego (an outside rclpy subscriber to /sim/ego/state, like `ros2 topic
echo`): the first frame after the fault whose speed fell by at least `BRAKE_DV` (2 m/s^2 over one
frame; the MRM's comfortable rate is 3) or that is at rest; its command was applied one frame
earlier, so t_brake = that frame's t - dt. Beside it, from the bridge's record, its first take-over
after the fault and the gap to the last valid command. Per fault: sim / wall time, time to braking,
speed at the fault and its peak while the fault lasts -- until the bridge handed control back
(without a take-over: until the controller's inputs can be fresh again after the fault ended; a
frozen bridge froze the world too: the frame in flight), at most `PEAK_WINDOW_S` -- restarts and
take-overs. The fault is stamped with the newest ego frame after the observer has taken every
message waiting in its queue (`Observer.drain`; how many, per fault: `drained`). A fault whose
episode ended (its outcome reached) before braking was due is counted apart. Since the bridge
re-anchors its real-time clock after a stall, a frozen bridge resumes at its pace instead of
bursting the missed frames. Per episode: its outcome against the same seed driven in-process
without faults (which the synchronous graph reproduces seed for seed), and for a collision the
sim time since the last fault's recovery.

The real-time graph is not deterministic (its frames wait on the scheduler), so an outcome that
differs from the in-process run is not by itself the fault's. `control_faults` (`stgat-hrl bench
faults-control`) drives a record's seeds again through the same real-time graph without faults
and adds that outcome to every episode: the flips with the faults against the fault-free graph,
beside the fault-free graph's own flips against the in-process run.
"""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..config import BRIDGE_NODE, NODES, STAGE_NODES, private_domain_id
from .launcher import interrupt_on_stop_signals, node_pids, start_launcher, stop_process, use_graph_env

KINDS = ("kill", "freeze")
# one round of the rotation: every stage node killed, then every node frozen (the bridge twice,
# so that each of the six nodes takes the same number of faults)
ROTATION: Tuple[Tuple[str, str], ...] = (tuple((n, "kill") for n in STAGE_NODES) + ((BRIDGE_NODE, "freeze"),)
                                         + tuple((n, "freeze") for n in NODES))
BRAKE_DV = 0.2           # [m/s] speed drop over one frame counted as braking (2 m/s^2 at dt 0.1)
REST_MPS = 0.1
PEAK_WINDOW_S = 5.0      # [s sim] peak speed after the fault over this window
FREEZE_S = (1.0, 3.0)    # [s wall] SIGSTOP .. SIGCONT
INPUT_TIMEOUT_S = 0.3    # [s sim] the controller's input watchdog (params/*.yaml stale_timeout_s)
BRAKE_DUE_S = 0.3        # [s sim] braking must be applied this soon after the fault
DIAG_PERIOD_S = 0.5      # the bridge's /diagnostics period in the bench (the stage nodes': 1 s)
RECOVER_TIMEOUT_S = 60.0  # [s wall] a graph not recovered by then: the shard's next faults wait on


def rotation(k: int) -> Tuple[str, str]:
    """The k-th fault of the rotation: (node, kind)."""
    return ROTATION[k % len(ROTATION)]


def fault_times(seed: int, first: Sequence[float], gap: Sequence[float]) -> Callable[[], float]:
    """The episode's fault moments: the first in `first`, then gaps in `gap` [s sim] (seeded)."""
    rng = np.random.default_rng(seed)
    state = {"n": 0}

    def draw() -> float:
        lo, hi = first if state["n"] == 0 else gap
        state["n"] += 1
        return round(float(rng.uniform(lo, hi)), 2)
    return draw


class Observer:
    """The graph seen from outside: ego frames (wall, t, speed, episode) and every node's newest
    /diagnostics (wall time of arrival, values)."""

    def __init__(self, node):
        from . import codecs as codec

        self.node = node
        self.states: List[tuple] = []
        self.received = 0           # messages taken, ego frames and diagnostics
        self.episode = -1
        self.diag: Dict[str, Tuple[float, Dict[str, str]]] = {}
        ss = codec.schema("/sim/ego/state")
        ds = codec.schema("/diagnostics")
        self.subs = [node.create_subscription(ss.msg_class(), ss.topic, self._on_state, ss.qos_profile()),
                     node.create_subscription(ds.msg_class(), ds.topic, self._on_diag, ds.qos_profile())]
        self._decode = codec.decode_ego_state

    def drain(self, max_s: float = 1.0) -> int:
        """Take every message already waiting (at most `max_s` of wall time); returns how many. The
        bench stamps a fault with the newest ego frame it has taken: when its process gets little of
        the CPU that six graphs share, frames wait in its queue and that stamp lags the simulator
        (a fault stamped at standstill in a car already driving off), so it drains them first."""
        import rclpy

        taken, end = 0, time.monotonic() + max_s
        while time.monotonic() < end:
            before = self.received
            rclpy.spin_once(self.node, timeout_sec=0.0)
            if self.received == before:
                break
            taken += self.received - before
        return taken

    def _on_state(self, m) -> None:
        from ..core.types import EGO

        self.received += 1
        s = self._decode(m)
        t = float(s.t)
        if not self.states or t < self.states[-1][1] - 1e-6:
            self.episode += 1       # the clock of a new episode starts again
        self.states.append((time.time(), t, float(s.ego[EGO["speed"]]), self.episode))

    def _on_diag(self, m) -> None:
        self.received += 1
        now = time.time()
        for st in m.status:
            self.diag[st.name] = (now, {kv.key: kv.value for kv in st.values})

    def recovered(self, since_wall: float) -> bool:
        """Every node reported since `since_wall` (one diagnostics period late at most), and every
        watchdog it reports is OK."""
        for n in NODES:
            at, vals = self.diag.get(n, (0.0, {}))
            if at < since_wall + DIAG_PERIOD_S:
                return False
            if any(k.startswith("watchdog/") and not v.startswith("OK") for k, v in vals.items()):
                return False
        return True

    def spin(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    def spin_until(self, until, timeout: float) -> bool:
        """Take messages until until() is true (True) or `timeout` [s wall] has passed (False)."""
        import rclpy

        end = time.monotonic() + timeout
        while True:
            rclpy.spin_once(self.node, timeout_sec=0.01)
            if until():
                return True
            if time.monotonic() >= end:
                return False

    def close(self) -> None:
        for s in self.subs:
            self.node.destroy_subscription(s)


def _measure(states: List[tuple], injected: Optional[Dict], dt: float) -> Dict:
    """Braking time and peak speed after the fault, from the ego frames of its episode."""
    if injected is None:
        return {"injected": False}
    out = {"injected": True, "fault_t": round(injected["t"], 3), "speed_at_fault": round(injected["speed"], 3)}
    i0 = injected["index"]
    episode = states[i0 - 1][3]
    after = []
    for s in states[i0:]:
        if s[3] != episode:
            break                                  # the next episode
        if s[1] > injected["t"] - 1e-9:
            after.append(s)
    until = injected.get("until_t")                # the bridge handed control back (or None)
    brake = None
    for a, b in zip([states[i0 - 1]] + after, after):
        if b[1] <= a[1]:
            continue
        if b[2] - a[2] <= -BRAKE_DV or b[2] < REST_MPS:
            brake = b
            break
    if brake is not None:
        out["brake_sim_s"] = round(max(brake[1] - dt - injected["t"], 0.0), 3)
        out["brake_wall_s"] = round(brake[0] - injected["wall"], 3)
    else:
        out["brake_sim_s"] = out["brake_wall_s"] = None
    t_end = injected["t"] + PEAK_WINDOW_S if until is None else min(until, injected["t"] + PEAK_WINDOW_S)
    win = [s[2] for s in after if s[1] <= t_end + 1e-9]
    out["peak_speed_after"] = round(max(win), 3) if win else None
    out["peak_window_end_s"] = round(t_end - injected["t"], 3)
    out["episode_ended_s"] = round(after[-1][1] - injected["t"], 3) if after else 0.0
    return out


def _launch(scenario: str, policy: str, seed_start: int, episodes: int, tmp: Path, time_limit_s: float,
            rtf: float, max_restarts: int, warm_standby: bool = False):
    over = tmp / "over.yaml"
    over.write_text(f"{BRIDGE_NODE}:\n  ros__parameters:\n    time_limit_s: {time_limit_s}\n"
                    f"    real_time_factor: {rtf}\n    diagnostics_period_s: {DIAG_PERIOD_S}\n")
    return start_launcher(["--scenario", scenario, "--policy", policy, "--episodes", str(episodes),
                           "--seed-start", str(seed_start), "--json", str(tmp / "out.json"), "--params-file",
                           str(over), "--no-camera", "--mode", "real_time", "--log-dir", str(tmp / "logs"),
                           "--max-restarts", str(max_restarts)] + (["--warm-standby"] if warm_standby else []))


def run_shard(node, scenario: str, policy: str, seed_start: int, n_faults: int, k0: int, time_limit_s: float,
              first: Sequence[float], gap: Sequence[float], rtf: float = 1.0, dt: float = 0.1,
              start_timeout_s: float = 240.0, log=print, warm_standby: bool = False) -> Dict:
    """One launcher, episodes from `seed_start` until `n_faults` faults of the rotation (from its
    k0-th) are injected and their episode has ended. Returns {faults, episodes, launcher_rc, ...}."""
    obs = Observer(node)
    faults: List[Dict] = []
    with tempfile.TemporaryDirectory(prefix="bench_faults_") as tmpd:
        tmp = Path(tmpd)
        p, lines = _launch(scenario, policy, seed_start, n_faults + 50, tmp, time_limit_s, rtf,
                           max_restarts=n_faults + 10, warm_standby=warm_standby)
        try:
            t_end = time.monotonic() + start_timeout_s + 4 * n_faults * (time_limit_s / rtf + 10)
            k, ep, next_t, draw = k0, -1, math.inf, None
            pending: Optional[Dict] = None      # the fault the graph has not recovered from yet
            last_done_episode = None
            while p.poll() is None and time.monotonic() < t_end:
                obs.spin(0.02)
                if not obs.states:
                    continue
                wall, t, speed, e = obs.states[-1]
                if e != ep:                      # a new episode: its own fault moments
                    if pending is not None:
                        pending["episode_ended_before_recovery"] = True
                    ep, draw = e, fault_times(seed_start + e, first, gap)
                    next_t = draw()
                    if k >= k0 + n_faults and last_done_episode is None:
                        last_done_episode = e - 1
                if last_done_episode is not None:
                    break                        # the last fault's episode has ended
                if pending is not None:
                    if pending.get("end_wall") is None:      # a killed node: restarted yet?
                        pid = node_pids(lines).get(pending["node"])
                        if pid is not None and pid != pending["pid"]:
                            pending["end_wall"] = time.time()
                    if pending.get("end_wall") is not None and obs.recovered(pending["end_wall"]):
                        if e == pending["episode"]:     # else: recovered in the next episode (flagged)
                            pending["recovered_t"] = t
                        pending["recover_wall_s"] = round(time.time() - pending["end_wall"], 3)
                        pending = None
                        next_t = t + (draw() if draw else gap[0])
                    elif time.time() - pending["wall"] > RECOVER_TIMEOUT_S:
                        pending["recovery_timeout"] = True
                        pending = None
                        next_t = t + gap[0]
                    continue
                if k >= k0 + n_faults or t < next_t:
                    continue
                name, kind = rotation(k)
                pid = node_pids(lines).get(name)
                if pid is None:
                    continue
                drained = obs.drain()            # the newest frame, not one from the queue
                wall, t, speed, e2 = obs.states[-1]
                if e2 != e:
                    continue                     # the episode ended meanwhile: the next one's moments
                f = {"k": k, "node": name, "kind": kind, "episode": e, "seed": seed_start + e, "pid": pid,
                     "planned_t": next_t, "wall": time.time(), "t": t, "speed": speed, "index": len(obs.states),
                     "drained": drained}
                k += 1
                if kind == "kill":
                    os.kill(pid, signal.SIGKILL)
                    f["end_wall"] = None
                else:
                    f["freeze_s"] = round(float(np.random.default_rng((seed_start, k)).uniform(*FREEZE_S)), 2)
                    os.kill(pid, signal.SIGSTOP)
                    try:
                        obs.spin(f["freeze_s"])
                    finally:                     # interrupted or not, no node is left frozen
                        os.kill(pid, signal.SIGCONT)
                    f["end_wall"] = time.time()
                faults.append(f)
                pending = f
            timed_out = p.poll() is None and last_done_episode is None
        finally:
            rc = stop_process(p, timeout=30)
        obs.spin(0.2)
        rec = json.loads((tmp / "out.json").read_text()) if (tmp / "out.json").is_file() else {}
        log_tail = lines[-30:]
    obs.close()
    details = rec.get("episodes_detail", [])
    g = rec.get("graph", {})
    g_eps = g.get("episodes", [])
    rows = []
    for f in faults:
        r = {key: f[key] for key in ("k", "node", "kind", "episode", "seed", "planned_t", "drained") if key in f}
        r.update({key: f[key] for key in ("freeze_s", "recover_wall_s", "recovery_timeout",
                                          "episode_ended_before_recovery") if key in f})
        if f.get("recovered_t") is not None:
            r["recovered_after_sim_s"] = round(f["recovered_t"] - f["t"], 3)
        ge = g_eps[f["episode"]] if f["episode"] < len(g_eps) else {}
        ev = own_takeovers(ge.get("takeover_events", []), f)
        # the fault's response (the window of its peak speed) lasts until the bridge hands control
        # back; without a take-over, until the controller's inputs can be fresh again after the
        # fault ended; a frozen bridge froze the world with it
        if f["node"] == BRIDGE_NODE:          # the simulator stood still: the frame in flight, no more
            f["until_t"] = f["t"] + dt
        elif ev and ev[0].get("handback_t") is not None:
            f["until_t"] = ev[0]["handback_t"]
        elif f.get("end_wall") is not None:
            later = [st[1] for st in obs.states[f["index"]:] if st[0] >= f["end_wall"] and st[3] == f["episode"]]
            f["until_t"] = later[0] + INPUT_TIMEOUT_S if later else None
        r.update(_measure(obs.states, f, dt))
        if ev:
            r["takeover_after_fault_sim_s"] = round(ev[0]["t"] - f["t"], 3)
            r["takeover_gap_sim_s"] = (None if ev[0]["last_valid_t"] is None
                                       else round(ev[0]["t"] - ev[0]["last_valid_t"], 3))
            r["takeover_brake"] = ev[0]["brake"]
        rows.append(r)
    episodes = []
    for e, d in enumerate(details):
        ge = g_eps[e] if e < len(g_eps) else {}
        ef = [r for r in rows if r["episode"] == e]
        ep = {"seed": d["seed"], "outcome": d["outcome"], "sim_time_s": d["sim_time_s"], "faults": len(ef),
              "restarts": sum((ge.get("restarts") or {}).values()), "takeovers": ge.get("takeovers", 0)}
        prev = [r for r in rows if r["episode"] == e - 1]
        ep["started_during_recovery"] = bool(prev and prev[-1].get("episode_ended_before_recovery"))
        if ef:
            last = ef[-1]
            rec_t = last["fault_t"] + (last.get("recovered_after_sim_s") or 0.0)
            ep["last_fault_t"] = last["fault_t"]
            ep["end_since_last_recovery_s"] = (round(d["sim_time_s"] - rec_t, 3)
                                               if last.get("recovered_after_sim_s") is not None else None)
        episodes.append(ep)
    ended = obs.episode if last_done_episode is not None else obs.episode + 1   # episodes the observer saw end
    return {"faults": rows, "episodes": episodes, "launcher_rc": rc, "timed_out": timed_out,
            "episodes_seen_ending": ended, "record_has_every_ended_episode": len(details) == ended,
            "record_incomplete": bool(rec.get("incomplete")), "launcher_tail": log_tail if rc not in (0, 130) else []}


def own_takeovers(events: Sequence[Dict], fault: Dict) -> List[Dict]:
    """The bridge's take-overs (its record's takeover_events of the fault's episode) that belong to
    this fault: begun at or after it and before the graph had recovered from it (the next fault of
    the episode comes only after that; a fault whose episode ended first owns the rest of it)."""
    end = fault.get("recovered_t")
    return [x for x in events if x["t"] >= fault["t"] - 1e-6 and (end is None or x["t"] <= end + 1e-6)]


def bridge_kill(node, scenario: str, policy: str, seed: int, t_kill: float, time_limit_s: float, rtf: float) -> Dict:
    """Kill the bridge (the simulator) at `t_kill`: the launcher must end the run and stop every node
    (the episode is lost), without hanging. Returns what happened."""
    obs = Observer(node)
    with tempfile.TemporaryDirectory(prefix="bench_faults_") as tmpd:
        tmp = Path(tmpd)
        p, lines = _launch(scenario, policy, seed, 1, tmp, time_limit_s, rtf, max_restarts=3)
        killed_at, t0 = None, time.monotonic()
        try:
            while p.poll() is None and time.monotonic() - t0 < 240 + time_limit_s / rtf:
                obs.spin(0.02)
                if killed_at is None and obs.states and obs.states[-1][1] >= t_kill:
                    pid = node_pids(lines).get(BRIDGE_NODE)
                    if pid is not None:
                        os.kill(pid, signal.SIGKILL)
                        killed_at = time.monotonic()
            ended_s = None if p.poll() is None or killed_at is None else round(time.monotonic() - killed_at, 2)
        finally:
            rc = stop_process(p, timeout=30)
        pids = node_pids(lines)
    obs.close()
    alive = [n for n, pid in pids.items() if _alive(pid)]
    return {"seed": seed, "t_kill": t_kill, "launcher_rc": rc, "launcher_ended_after_s": ended_s,
            "nodes_left_running": alive, "outcome": "lost"}


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split()[2] != "Z"
    except OSError:
        return False


def baselines(scenario: str, policy: str, seeds: Sequence[int], time_limit_s: float) -> Dict[int, Dict]:
    """The same seeds driven in-process, without faults: {seed: episode detail}."""
    from ..drivers.registry import make_driver
    from ..evaluation.runner import drive_episode
    from ..sim import make_env

    env = make_env(scenario, time_limit_s=time_limit_s)
    driver = make_driver(policy, scenario=scenario)
    return {s: drive_episode(env, driver, s) for s in seeds}


def _ended_first(r: Dict) -> bool:
    """The episode ended (its outcome reached) before braking was due."""
    return r.get("episode_ended_s") is not None and r["episode_ended_s"] <= BRAKE_DUE_S + 1e-6


def _stats(v: List[float]) -> Dict:
    return {"n": len(v), "max": max(v) if v else None, "median": float(np.median(v)) if v else None,
            "p95": float(np.percentile(v, 95)) if v else None}


def summarise_faults(rows: List[Dict], episodes: List[Dict], base: Dict[int, Dict]) -> Dict:
    """Per node and kind (braking, speed rise, take-over gap, restarts) and over the episodes
    (outcome with the faults against without; collisions after a success without, by the sim time
    from the last fault's recovery to the collision)."""
    groups: Dict[str, Dict] = {}
    for r in rows:
        g = groups.setdefault(f"{r['node']}/{r['kind']}", {"faults": 0, "no_brake_seen": 0, "ended_before_braking_due": 0,
                                                          "recovery_timeouts": 0,
                                                          "_brake": [], "_wall": [], "_rise": [], "_gap": []})
        g["faults"] += 1
        if r.get("brake_sim_s") is not None:
            g["_brake"].append(r["brake_sim_s"])
            g["_wall"].append(r["brake_wall_s"])
        elif _ended_first(r):
            g["ended_before_braking_due"] += 1
        else:
            g["no_brake_seen"] += 1
        if r.get("peak_speed_after") is not None:
            g["_rise"].append(round(r["peak_speed_after"] - r["speed_at_fault"], 3))
        if r.get("takeover_gap_sim_s") is not None:
            g["_gap"].append(r["takeover_gap_sim_s"])
        g["recovery_timeouts"] += int(bool(r.get("recovery_timeout")))
    for g in groups.values():
        g["brake_sim_s"], g["brake_wall_s"] = _stats(g.pop("_brake")), _stats(g.pop("_wall"))
        g["speed_rise"], g["takeover_gap_sim_s"] = _stats(g.pop("_rise")), _stats(g.pop("_gap"))
    per_node: Dict[str, int] = {}
    for r in rows:
        per_node[r["node"]] = per_node.get(r["node"], 0) + 1
    pairs: Dict[str, int] = {}
    bad = []
    for ep in _counted(episodes):
        b = base.get(ep["seed"], {}).get("outcome")
        key = f"{b} -> {ep['outcome']}"
        pairs[key] = pairs.get(key, 0) + 1
        if b == "success" and ep["outcome"] == "collision":
            bad.append({"seed": ep["seed"], "collision_t": ep["sim_time_s"], "last_fault_t": ep.get("last_fault_t"),
                        "since_last_recovery_s": ep.get("end_since_last_recovery_s")})
    stage = [r for r in rows if r["node"] != BRIDGE_NODE]   # a frozen bridge stops time itself
    brake = [r["brake_sim_s"] for r in stage if r.get("brake_sim_s") is not None]
    rise = [r["peak_speed_after"] - r["speed_at_fault"] for r in rows if r.get("peak_speed_after") is not None]
    gaps = [r["takeover_gap_sim_s"] for r in rows if r.get("takeover_gap_sim_s") is not None]
    return {
        "per_kind": groups, "faults_per_node": per_node, "faults": len(rows),
        "episodes_with_faults": sum(1 for ep in episodes if ep["faults"]),
        "episodes_started_during_recovery": sum(1 for ep in episodes if ep.get("started_during_recovery")),
        "outcome_without_to_with": pairs,
        "collision_with_faults_success_without": bad,
        "stage_faults_brake_sim_s_max": max(brake) if brake else None,
        "stage_faults_no_brake_seen": sum(1 for r in stage if r.get("brake_sim_s") is None and not _ended_first(r)),
        "stage_faults_ended_before_braking_due": sum(1 for r in stage if r.get("brake_sim_s") is None
                                                     and _ended_first(r)),
        "takeover_gap_sim_s_max": max(gaps) if gaps else None,
        "speed_rise_max": round(max(rise), 3) if rise else None,
    }


def run_control(scenario: str, policy: str, seed_start: int, episodes: int, time_limit_s: float,
                rtf: float = 1.0, warm_standby: bool = False) -> Dict:
    """`episodes` seeds from `seed_start` through the real-time graph of a fault shard, without
    faults: {launcher_rc, timed_out, episodes: [{seed, outcome, sim_time_s}]}."""
    with tempfile.TemporaryDirectory(prefix="bench_faults_control_") as tmpd:
        tmp = Path(tmpd)
        p, lines = _launch(scenario, policy, seed_start, episodes, tmp, time_limit_s, rtf, max_restarts=3,
                           warm_standby=warm_standby)
        timed_out = False
        try:
            p.wait(timeout=240 + episodes * (time_limit_s / rtf + 10))
        except subprocess.TimeoutExpired:
            timed_out = True
        finally:
            rc = stop_process(p, timeout=30)
        rec = json.loads((tmp / "out.json").read_text()) if (tmp / "out.json").is_file() else {}
    return {"launcher_rc": rc, "timed_out": timed_out, "launcher_tail": lines[-30:] if rc != 0 else [],
            "episodes": [{k: d[k] for k in ("seed", "outcome", "sim_time_s")} for d in rec.get("episodes_detail", [])]}


def _counted(episodes: Sequence[Dict]) -> List[Dict]:
    """The episodes an outcome comparison counts: with faults, not begun while the graph recovered."""
    return [e for e in episodes if e["faults"] and not e.get("started_during_recovery")]


def _pairs(episodes: Sequence[Dict], before: str, after: str) -> Dict[str, int]:
    out: Dict[str, int] = {}
    for e in episodes:
        if e.get(before) is not None and e.get(after) is not None:
            key = f"{e[before]} -> {e[after]}"
            out[key] = out.get(key, 0) + 1
    return out


def summarise_control(episodes: Sequence[Dict]) -> Dict:
    """Outcome pairs of the counted episodes: fault-free graph -> with faults (what the faults
    changed), in-process -> fault-free graph (what real-time scheduling alone changes)."""
    eps = _counted(episodes)
    return {"graph_without_to_with": _pairs(eps, "outcome_graph_without", "outcome"),
            "inprocess_to_graph_without": _pairs(eps, "outcome_without", "outcome_graph_without"),
            "collision_with_faults_success_in_graph_without": [
                {"seed": e["seed"], "collision_t": e["sim_time_s"], "since_last_recovery_s": e.get("end_since_last_recovery_s")}
                for e in eps if e.get("outcome_graph_without") == "success" and e["outcome"] == "collision"],
            "episodes_compared": sum(1 for e in eps if e.get("outcome_graph_without") is not None)}


def _shard_main(argv: Sequence[str]) -> int:
    """`python -m stgat_hrl_ros.ros.faults SPEC.json OUT.json`: one shard in this process's
    ROS_DOMAIN_ID (bench_faults and control_faults start these)."""
    from ..core.files import atomic_write_json

    spec = json.loads(Path(argv[0]).read_text())
    interrupt_on_stop_signals()                       # the bench stopped: stop this shard's launcher too
    if spec.get("control"):
        atomic_write_json(argv[1], run_control(spec["scenario"], spec["policy"], spec["seed_start"], spec["episodes"],
                                               spec["time_limit_s"], spec["rtf"], spec.get("warm_standby", False)))
        return 0
    import rclpy

    rclpy.init()
    node = rclpy.create_node(f"bench_faults_{os.getpid()}")
    try:
        out = run_shard(node, spec["scenario"], spec["policy"], spec["seed_start"], spec["n_faults"], spec["k0"],
                        spec["time_limit_s"], spec["first"], spec["gap"], spec["rtf"],
                        log=lambda s: print(s, flush=True), warm_standby=spec.get("warm_standby", False))
        if spec.get("bridge_kills"):
            out["bridge_kills"] = [bridge_kill(node, spec["scenario"], spec["policy"], s, t, spec["time_limit_s"],
                                               spec["rtf"]) for s, t in spec["bridge_kills"]]
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    atomic_write_json(argv[1], out)
    return 0


SEED_BLOCK = 10_000          # shard j of a campaign drives seeds from seed_start + SEED_BLOCK * j


def control_faults(rec: Dict, log=print) -> Dict:
    """A fault-campaign record with every episode's seed driven again through the same real-time
    graph without faults (`outcome_graph_without`), one shard per campaign shard, all at once, and
    its summary under "control". Raises ValueError for a record that is not this bench's."""
    if rec.get("benchmark") != "faults" or not isinstance(rec.get("episodes"), list) or "seed_block" not in rec:
        raise ValueError("not a fault-campaign record of `stgat-hrl bench faults` (no benchmark/episodes/seed_block)")
    blocks: Dict[int, List[int]] = {}
    for e in rec["episodes"]:
        blocks.setdefault((e["seed"] - rec["seed_start"]) // rec["seed_block"], []).append(e["seed"])
    specs = []
    for j, seeds in sorted(blocks.items()):
        first = rec["seed_start"] + j * rec["seed_block"]
        if sorted(seeds) != list(range(first, first + len(seeds))):
            raise ValueError(f"shard {j}'s episodes are not the consecutive seeds from {first}")
        specs.append({"control": True, "scenario": rec["scenario"], "policy": rec["policy"], "seed_start": first,
                      "episodes": len(seeds), "time_limit_s": rec["time_limit_s"], "rtf": rec["real_time_factor"],
                      "warm_standby": rec.get("warm_standby", False)})    # the campaign's graphs, as they were
        log(f"control shard {len(specs) - 1}: {len(seeds)} episodes from seed {first}")
    t0 = time.time()
    shards = _run_shards(specs, log)
    got = {e["seed"]: e for sh in shards for e in sh["episodes"]}
    out = dict(rec, episodes=[dict(e, outcome_graph_without=got.get(e["seed"], {}).get("outcome"),
                                   sim_time_s_graph_without=got.get(e["seed"], {}).get("sim_time_s"))
                              for e in rec["episodes"]])
    out["control"] = {"baseline": "the real-time graph, same seeds, same time limit, no faults",
                      "wall_s": round(time.time() - t0, 1),
                      "shards": [{k: sh.get(k) for k in ("launcher_rc", "timed_out", "launcher_tail")} for sh in shards],
                      "episodes_driven": len(got), "summary": summarise_control(out["episodes"])}
    return out


def _run_shards(specs: Sequence[Dict], log=print) -> List[Dict]:
    """Each spec a `python -m stgat_hrl_ros.ros.faults` shard in its own session and ROS domain, all
    at once; their results in order. Interrupted (Ctrl-C, SIGTERM): every shard is stopped."""
    use_graph_env()
    base_domain = int(os.environ["ROS_DOMAIN_ID"])
    t0 = time.time()
    procs = []
    with tempfile.TemporaryDirectory(prefix="bench_faults_run_") as tmpd:
        tmp = Path(tmpd)
        try:
            for j, spec in enumerate(specs):
                (tmp / f"spec{j}.json").write_text(json.dumps(spec))
                env = dict(os.environ, ROS_DOMAIN_ID=str(private_domain_id(base_domain + j)))
                with open(tmp / f"shard{j}.log", "w") as fh:
                    procs.append(subprocess.Popen([sys.executable, "-m", "stgat_hrl_ros.ros.faults",
                                                   str(tmp / f"spec{j}.json"), str(tmp / f"out{j}.json")], env=env,
                                                  stdout=fh, stderr=subprocess.STDOUT, start_new_session=True))
                log(f"shard {j} started, ROS_DOMAIN_ID {env['ROS_DOMAIN_ID']}")
            for j, pr in enumerate(procs):
                pr.wait()
                log(f"shard {j} done (exit {pr.returncode}) after {time.time() - t0:.0f} s")
        finally:
            for pr in procs:
                stop_process(pr, timeout=40)
        out = []
        for j in range(len(specs)):
            f = tmp / f"out{j}.json"
            if not f.is_file():
                raise RuntimeError(f"fault shard {j} wrote no result; its log:\n" + (tmp / f"shard{j}.log").read_text()[-3000:])
            out.append(json.loads(f.read_text()))
    return out


def bench_faults(scenario: str, policy: str, faults_per_node: int, seed_start: int, time_limit_s: float,
                 first: Sequence[float] = (3.0, 8.0), gap: Sequence[float] = (4.0, 8.0), rtf: float = 1.0,
                 jobs: int = 1, bridge_kills: int = 1, log=print, warm_standby: bool = False) -> Dict:
    """`jobs` shards in parallel, each its own launcher, ROS domain and share of the rotation; then
    the in-process baselines of every seed that took a fault. warm_standby: the launchers keep a
    warm standby per stage node (stgat-hrl-launch --warm-standby)."""
    rounds = math.ceil(faults_per_node * len(NODES) / len(ROTATION))     # rounds of the rotation in all
    per_shard = [len(ROTATION) * (rounds // jobs + (1 if j < rounds % jobs else 0)) for j in range(jobs)]
    t0 = time.time()
    specs = []
    for j, n in enumerate(per_shard):
        specs.append({"scenario": scenario, "policy": policy, "seed_start": seed_start + j * SEED_BLOCK, "n_faults": n,
                      "k0": 0, "time_limit_s": time_limit_s, "first": list(first), "gap": list(gap), "rtf": rtf,
                      "warm_standby": bool(warm_standby),
                      "bridge_kills": ([[seed_start + j * SEED_BLOCK + SEED_BLOCK - 1 - i, float(first[0])]
                                        for i in range(bridge_kills)] if j == 0 else [])})
        log(f"shard {j}: {n} faults from seed {specs[-1]['seed_start']}")
    shards = _run_shards(specs, log)
    wall_s = round(time.time() - t0, 1)
    rows = [r for s in shards for r in s["faults"]]
    episodes = [e for s in shards for e in s["episodes"]]
    seeds = sorted({e["seed"] for e in episodes if e["faults"]})
    log(f"{len(rows)} faults in {len(episodes)} episodes ({wall_s} s); in-process baselines of {len(seeds)} seeds")
    base = baselines(scenario, policy, seeds, time_limit_s)
    for e in episodes:
        b = base.get(e["seed"])
        if b is not None:
            e["outcome_without"], e["sim_time_s_without"] = b["outcome"], b["sim_time_s"]
    return {"benchmark": "faults", "scenario": scenario, "policy": policy, "faults_per_node_target": faults_per_node,
            "jobs": jobs, "seed_start": seed_start, "seed_block": SEED_BLOCK, "time_limit_s": time_limit_s,
            "real_time_factor": rtf, "warm_standby": bool(warm_standby), "first_fault_s": list(first),
            "fault_gap_s": list(gap),
            "brake_dv_mps": BRAKE_DV, "peak_window_s": PEAK_WINDOW_S, "freeze_s": list(FREEZE_S),
            "rotation": [list(x) for x in ROTATION], "wall_s": wall_s,
            "baseline": "in-process, same seeds, same time limit, no faults",
            "shards": [{k: s.get(k) for k in ("launcher_rc", "timed_out", "record_incomplete", "episodes_seen_ending",
                                              "record_has_every_ended_episode", "launcher_tail")} for s in shards],
            "bridge_kills": [b for s in shards for b in s.get("bridge_kills", [])],
            "faults": rows, "episodes": episodes, "summary": summarise_faults(rows, episodes, base)}


if __name__ == "__main__":
    raise SystemExit(_shard_main(sys.argv[1:]))
