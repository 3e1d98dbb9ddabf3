"""Fault injection as a benchmark (`stgat-hrl bench faults`, issue 15).

Episode i (seed seed_start + i) runs the node graph (stgat-hrl-launch, one episode, real-time
mode) and injects one fault into node NODES[i % 6] -- kind `kill` (SIGKILL; the launcher restarts
a stage node) for the first six episodes of every twelve, `freeze` (SIGSTOP, then SIGCONT after
1-3 s of wall time) for the next six -- at a sim time drawn uniformly from [fault_t_min, fault_t_max]
(numpy rng seeded with the episode's seed). The same seed also runs without a fault (baseline).

An outside observer (an rclpy node in this process, like `ros2 topic echo`) reads /sim/ego/state.
"Braking applied at the vehicle" is read off the ego itself (so a deceleration the policy was
making anyway counts too; the bridge's first take-over after the fault and its gap to the last
valid command are reported beside it, from the bridge's record): the first frame after the fault whose
speed fell by at least `BRAKE_DV` (2 m/s^2 over one frame; the MRM's comfortable rate is 3) or that
is at rest; its command was applied one frame earlier, so t_brake = that frame's t - dt. Reported
per fault: fault sim / wall time, time to braking (sim and wall), ego speed at the fault and its
peak in the `PEAK_WINDOW_S` after, outcome with and without the fault, node restarts and
watchdog take-overs (from the bridge's record). A killed bridge is the simulator itself: that
episode has no outcome (`lost`).
"""
from __future__ import annotations

import json
import os
import signal
import tempfile
import time
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np

from ..config import NODES
from .launcher import node_pids, start_launcher, use_graph_env

KINDS = ("kill", "freeze")
BRAKE_DV = 0.2           # [m/s] speed drop over one frame counted as braking (2 m/s^2 at dt 0.1)
REST_MPS = 0.1
PEAK_WINDOW_S = 5.0      # [s sim] peak speed after the fault over this window


def plan(episodes: int, seed_start: int, t_min: float, t_max: float) -> List[Dict]:
    """The faults of a run: node, kind, sim time, freeze length, per episode (seeded)."""
    out = []
    for i in range(episodes):
        seed = seed_start + i
        rng = np.random.default_rng(seed)
        out.append({"seed": seed, "node": NODES[i % len(NODES)], "kind": KINDS[(i // len(NODES)) % len(KINDS)],
                    "t_fault": round(float(rng.uniform(t_min, t_max)), 2),
                    "freeze_s": round(float(rng.uniform(1.0, 3.0)), 2)})
    return out


def _launch(scenario: str, policy: str, seed: int, tmp: Path, time_limit_s: float, rtf: float):
    over = tmp / "over.yaml"
    over.write_text(f"sim_bridge_node:\n  ros__parameters:\n    time_limit_s: {time_limit_s}\n"
                    f"    real_time_factor: {rtf}\n    diagnostics_period_s: 0.5\n")
    return start_launcher(["--scenario", scenario, "--policy", policy, "--episodes", "1", "--seed-start", str(seed),
                           "--json", str(tmp / "out.json"), "--params-file", str(over), "--no-camera",
                           "--mode", "real_time", "--log-dir", str(tmp / "logs")])


class _Observer:
    def __init__(self, node):
        from . import codecs as codec

        self.node = node
        self.states: List[tuple] = []      # (wall, t, speed, stamp)
        ss = codec.schema("/sim/ego/state")
        self.sub = node.create_subscription(ss.msg_class(), ss.topic, self._on, ss.qos_profile())
        self._decode = codec.decode_ego_state

    def _on(self, m) -> None:
        from ..core.types import EGO

        s = self._decode(m)
        self.states.append((time.time(), float(s.t), float(s.ego[EGO["speed"]]), s.stamp_ns))

    def spin(self, seconds: float) -> None:
        import rclpy

        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=0.02)

    def close(self) -> None:
        self.node.destroy_subscription(self.sub)


def run_one(node, scenario: str, policy: str, seed: int, fault: Optional[Dict], time_limit_s: float,
            rtf: float = 1.0, dt: float = 0.1, start_timeout_s: float = 240.0) -> Dict:
    """One episode of the graph with `fault` injected (None: the baseline). Returns the measurement."""
    from .launcher import stop_process

    obs = _Observer(node)
    with tempfile.TemporaryDirectory(prefix="bench_faults_") as tmpd:
        tmp = Path(tmpd)
        p, lines = _launch(scenario, policy, seed, tmp, time_limit_s, rtf)
        res: Dict = {"seed": seed}
        try:
            t_end = time.monotonic() + start_timeout_s + time_limit_s / rtf * 3
            injected = None
            while p.poll() is None and time.monotonic() < t_end:
                obs.spin(0.02)
                if fault and injected is None and obs.states and obs.states[-1][1] >= fault["t_fault"]:
                    pid = node_pids(lines).get(fault["node"])
                    if pid is None:
                        continue
                    injected = {"wall": time.time(), "t": obs.states[-1][1], "speed": obs.states[-1][2],
                                "index": len(obs.states)}
                    if fault["kind"] == "kill":
                        os.kill(pid, signal.SIGKILL)
                    else:
                        os.kill(pid, signal.SIGSTOP)
                        obs.spin(fault["freeze_s"])
                        os.kill(pid, signal.SIGCONT)
            timed_out = p.poll() is None
        finally:
            stop_process(p, timeout=20)
        obs.spin(0.2)
        obs.close()
        rec = None
        if (tmp / "out.json").is_file():
            rec = json.loads((tmp / "out.json").read_text())
        res["outcome"] = rec["episodes_detail"][0]["outcome"] if rec and rec.get("episodes") else "lost"
        res["launcher_rc"] = p.returncode
        res["timed_out"] = timed_out
        if rec:
            g = rec.get("graph", {})
            res["restarts"] = sum(g.get("restarts", {}).values())
            res["takeovers"] = g.get("takeovers", 0)
            res["stale_brakes"] = g.get("nodes", {}).get("controller_node", {}).get("stale_brakes")
        if fault:
            res.update(fault)
            res.update(_measure(obs.states, injected, dt))
            # the bridge's own account: its first take-over after the fault (t, the last valid command's t)
            eps = (rec or {}).get("graph", {}).get("episodes") or [{}]
            ev = [e for e in eps[0].get("takeover_events", []) if injected and e["t"] >= injected["t"] - 1e-6]
            if ev:
                res["takeover_after_fault_sim_s"] = round(ev[0]["t"] - injected["t"], 3)
                res["takeover_gap_sim_s"] = (None if ev[0]["last_valid_t"] is None
                                             else round(ev[0]["t"] - ev[0]["last_valid_t"], 3))
                res["takeover_brake"] = ev[0]["brake"]
    return res


def _measure(states: List[tuple], injected: Optional[Dict], dt: float) -> Dict:
    if injected is None:
        return {"injected": False}
    out = {"injected": True, "fault_t": round(injected["t"], 3), "speed_at_fault": round(injected["speed"], 3)}
    after = [s for s in states[injected["index"]:] if s[1] > injected["t"] - 1e-9]
    brake = None
    for a, b in zip([states[injected["index"] - 1]] + after, after):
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
    win = [s[2] for s in after if s[1] <= injected["t"] + PEAK_WINDOW_S]
    out["peak_speed_after"] = round(max(win), 3) if win else None
    return out


def summarise_faults(rows: List[Dict], baselines: Dict[int, Dict]) -> Dict:
    """Per node and kind: counts, braking times (max, median), speed rise, outcomes with/without."""
    groups: Dict[str, Dict] = {}
    for r in rows:
        key = f"{r['node']}/{r['kind']}"
        g = groups.setdefault(key, {"faults": 0, "brake_sim_s": [], "brake_wall_s": [], "speed_rise": [],
                                    "outcomes": [], "baseline_outcomes": [], "restarts": 0, "takeovers": 0,
                                    "no_brake_seen": 0, "collision_with_fault_success_without": 0})
        g["faults"] += 1
        if r.get("brake_sim_s") is not None:
            g["brake_sim_s"].append(r["brake_sim_s"])
            g["brake_wall_s"].append(r["brake_wall_s"])
        else:
            g["no_brake_seen"] += 1
        if r.get("peak_speed_after") is not None:
            g["speed_rise"].append(round(r["peak_speed_after"] - r["speed_at_fault"], 3))
        base = baselines.get(r["seed"], {}).get("outcome")
        g["outcomes"].append(r["outcome"])
        g["baseline_outcomes"].append(base)
        g["restarts"] += int(r.get("restarts") or 0)
        g["takeovers"] += int(r.get("takeovers") or 0)
        if base == "success" and r["outcome"] == "collision":
            g["collision_with_fault_success_without"] += 1
    for g in groups.values():
        for k in ("brake_sim_s", "brake_wall_s", "speed_rise"):
            v = g[k]
            g[f"{k}_max"] = max(v) if v else None
            g[f"{k}_median"] = float(np.median(v)) if v else None
    return groups


def bench_faults(scenario: str, policy: str, episodes: int, seed_start: int, time_limit_s: float,
                 t_min: float = 3.0, t_max: float = 10.0, rtf: float = 1.0, log=print) -> Dict:
    import rclpy

    use_graph_env()
    faults = plan(episodes, seed_start, t_min, t_max)
    rclpy.init()
    node = rclpy.create_node(f"bench_faults_{os.getpid()}")
    rows, baselines = [], {}
    try:
        for f in faults:
            baselines[f["seed"]] = base = run_one(node, scenario, policy, f["seed"], None, time_limit_s, rtf)
            row = run_one(node, scenario, policy, f["seed"], f, time_limit_s, rtf)
            rows.append(row)
            log(f"seed {f['seed']} {f['node']}/{f['kind']} at {f['t_fault']} s: braking after "
                f"{row.get('brake_sim_s')} s sim / {row.get('brake_wall_s')} s wall, speed {row.get('speed_at_fault')}"
                f" -> peak {row.get('peak_speed_after')}, outcome {row['outcome']} (without: {base['outcome']}), "
                f"restarts {row.get('restarts')}, take-overs {row.get('takeovers')}")
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return {"benchmark": "faults", "scenario": scenario, "policy": policy, "episodes": episodes,
            "seed_start": seed_start, "time_limit_s": time_limit_s, "real_time_factor": rtf,
            "fault_window_s": [t_min, t_max], "brake_dv_mps": BRAKE_DV, "peak_window_s": PEAK_WINDOW_S,
            "faults": rows, "baselines": [baselines[k] for k in sorted(baselines)],
            "summary": summarise_faults(rows, baselines)}
