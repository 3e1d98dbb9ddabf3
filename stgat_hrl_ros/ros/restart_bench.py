"""`stgat-hrl bench restart`: how long a killed stage node is gone, with and without the launcher's
warm standbys (`stgat-hrl-launch --warm-standby`, ros/node.py wait_as_standby), measured in one
run on one machine so that the two configurations see the same load.

Each configuration is one synchronous graph (`stgat-hrl-launch`, the policy's stages) driving
episodes back to back; each stage node is killed (SIGKILL) `kills` times in turn. Per kill, from
the kill (wall time): `back_s`, until the node's first /diagnostics report from the new process
(its frame counter starts again), and `working_s`, until a report of the new process that has
processed a frame. The bridge publishes an unanswered frame again after 0.5 s (sync_timeout_s),
so `working_s` is the node's own delay, not the bridge's retry period."""
from __future__ import annotations

import os
import signal
import statistics
import tempfile
import time
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from ..config import BRIDGE_NODE, STAGE_NODES
from .launcher import node_pids, start_launcher, stop_process

DIAG_PERIOD_S = 0.2      # [s] the stage nodes' /diagnostics period in this bench
SETTLE_S = 2.0           # [s wall] after a node works again, before the next kill
GIVE_UP_S = 90.0         # [s wall] a node not back by then is recorded as None


def _frames(obs, name: str) -> Optional[int]:
    got = obs.diag.get(name)
    try:
        return int(got[1].get("frames", "")) if got else None
    except ValueError:
        return None


def run_configuration(obs, scenario: str, policy: str, nodes: Sequence[str], kills: int, standby: bool,
                      seed_start: int, log=print) -> List[Dict]:
    """One graph; every node in `nodes` killed `kills` times in turn. A row per kill."""
    rows: List[Dict] = []
    with tempfile.TemporaryDirectory(prefix="bench_restart_") as tmpd:
        tmp = Path(tmpd)
        over = tmp / "over.yaml"
        over.write_text(f"{BRIDGE_NODE}:\n  ros__parameters:\n    sync_timeout_s: 0.5\n    camera_enabled: false\n"
                        + "".join(f"{n}:\n  ros__parameters:\n    diagnostics_period_s: {DIAG_PERIOD_S}\n"
                                  for n in STAGE_NODES))
        args = ["--scenario", scenario, "--policy", policy, "--episodes", "100000", "--seed-start", str(seed_start),
                "--params-file", str(over), "--no-camera", "--log-dir", str(tmp / "logs"),
                "--max-restarts", str(kills + 2)] + (["--warm-standby"] if standby else [])
        p, lines = start_launcher(args)
        try:
            if not obs.spin_until(lambda: all((_frames(obs, n) or 0) > 20 for n in nodes), 240):
                raise RuntimeError("the graph did not start driving:\n" + "".join(lines)[-3000:])
            for k in range(kills):
                for name in nodes:
                    obs.spin(SETTLE_S)
                    before = _frames(obs, name) or 0
                    pid = node_pids(lines)[name]
                    t0 = time.time()
                    os.kill(pid, signal.SIGKILL)
                    def fresh():   # a report after the kill whose frame counter started again
                        frames = _frames(obs, name)
                        return obs.diag.get(name, (0,))[0] > t0 and (before if frames is None else frames) < before

                    back = obs.spin_until(fresh, GIVE_UP_S)
                    t_back = time.time() - t0 if back else None
                    working = back and obs.spin_until(lambda: fresh() and (_frames(obs, name) or 0) > 0, GIVE_UP_S)
                    t_work = time.time() - t0 if working else None
                    rows.append({"standby": standby, "node": name, "kill": k, "back_s": _r(t_back),
                                 "working_s": _r(t_work),
                                 "from_standby": any(f"restarted {name}" in ln and "warm standby" in ln
                                                     for ln in lines[-20:])})
                    log(f"{'standby' if standby else 'plain  '} {name:16s} kill {k}: back after {rows[-1]['back_s']} s, "
                        f"working after {rows[-1]['working_s']} s")
        finally:
            stop_process(p, timeout=20)
    return rows


def _r(x: Optional[float]) -> Optional[float]:
    return None if x is None else round(x, 2)


def bench_restart(scenario: str, policy: str, kills: int, nodes: Sequence[str] = STAGE_NODES,
                  seed_start: int = 770_000, log=print) -> Dict:
    """Both configurations (plain restarts, then warm standbys), the rows and per node the medians
    and their ratio (standby / plain)."""
    import rclpy

    from .faults import Observer
    from .launcher import use_graph_env

    use_graph_env()
    rclpy.init()
    node = rclpy.create_node(f"bench_restart_{os.getpid()}")
    try:
        obs = Observer(node)
        rows = []
        for standby in (False, True):
            obs.diag.clear()
            rows += run_configuration(obs, scenario, policy, nodes, kills, standby, seed_start, log)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return {"benchmark": "restart", "scenario": scenario, "policy": policy, "kills_per_node": kills,
            "diagnostics_period_s": DIAG_PERIOD_S, "rows": rows, "summary": summarise_restart(rows, nodes)}


def summarise_restart(rows: Sequence[Dict], nodes: Sequence[str]) -> Dict[str, Dict]:
    """Per node: the median back_s / working_s of each configuration (None where no kill came back)
    and working_ratio = standby / plain."""
    summary = {}
    for name in nodes:
        med = {}
        for standby in (False, True):
            for key in ("back_s", "working_s"):
                xs = [r[key] for r in rows if r["node"] == name and r["standby"] == standby and r[key] is not None]
                med[f"{key}_{'standby' if standby else 'plain'}"] = round(statistics.median(xs), 2) if xs else None
        a, b = med["working_s_plain"], med["working_s_standby"]
        med["working_ratio"] = round(b / a, 3) if a and b else None
        summary[name] = med
    return summary


def format_restart(rec: Dict) -> str:
    lines = [f"{'node':16s} {'plain back/working [s]':>24s} {'standby back/working [s]':>26s} {'ratio':>6s}"]
    for name, m in rec["summary"].items():
        lines.append(f"{name:16s} {str(m['back_s_plain']):>11s} / {str(m['working_s_plain']):<10s} "
                     f"{str(m['back_s_standby']):>12s} / {str(m['working_s_standby']):<11s} {str(m['working_ratio']):>6s}")
    return "\n".join(lines)
