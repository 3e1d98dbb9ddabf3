"""Soak as a benchmark (`stgat-hrl bench soak`): the node graph in real-time mode for
`minutes` of wall time, episodes back to back (stgat-hrl-launch, seeds from seed_start), watched
from outside like a user would (`ros2 topic echo`, `top`):

- an observer rclpy node in this process stamps the wall time at which each frame's
  /sim/ego/state and the /control/command of the same header stamp arrive here; the difference
  is the frame's cycle latency (bridge publish -> five stages -> command, plus one DDS hop to this
  observer on each end, which cancels). A command later than one frame (0.1 s / real-time factor)
  or missing is a frame deadline miss; misses over `MISS_MS` are counted separately;
- the bridge's own counter of frames whose command was not there when the frame was applied
  (`late_commands` on /diagnostics);
- every node's resident memory (VmRSS) and CPU time from /proc, every `sample_s` [s] (pids from
  the launcher's "started" line and its restarts).

Per minute: frames, latency p50 / p95 / p99 / max, misses, RSS per node. Summary: each node's RSS
growth between minute `growth_from` and the last minute, misses over MISS_MS, the spread of the
per-minute p99 (the part-minute after the last whole one is a row marked `partial`, left out of
the summary unless it is all there is). Stopped with SIGINT to the launcher's process group, so its record of the finished
episodes (marked incomplete) is read back: outcomes and node restarts.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np

from ..config import BRIDGE_NODE

MISS_MS = 100.0          # no frame's command later than this (the soak's deadline)


def rss_mb(pid: int) -> Optional[float]:
    """Resident set size [MiB] of a process (/proc/<pid>/status VmRSS), None if it is gone."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for ln in f:
                if ln.startswith("VmRSS:"):
                    return int(ln.split()[1]) / 1024.0
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        return None
    return None


def cpu_s(pid: int) -> Optional[float]:
    """User + system CPU time [s] of a process (/proc/<pid>/stat), None if it is gone."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            parts = f.read().rsplit(")", 1)[1].split()
        return (int(parts[11]) + int(parts[12])) / os.sysconf("SC_CLK_TCK")
    except (FileNotFoundError, ProcessLookupError, PermissionError, IndexError):
        return None


class _Observer:
    def __init__(self, node):
        from . import codecs as codec

        self.state_at: Dict[int, float] = {}      # stamp -> wall time received
        self.cmd_at: Dict[int, float] = {}
        self.late_commands = 0
        ss, cs, ds = codec.schema("/sim/ego/state"), codec.schema("/control/command"), codec.schema("/diagnostics")
        from .codecs.primitives import header_ns

        node.create_subscription(ss.msg_class(), ss.topic,
                                 lambda m: self.state_at.setdefault(header_ns(m), time.monotonic()), ss.qos_profile())
        node.create_subscription(cs.msg_class(), cs.topic,
                                 lambda m: self.cmd_at.setdefault(header_ns(m), time.monotonic()), cs.qos_profile())
        node.create_subscription(ds.msg_class(), ds.topic, self._on_diag, ds.qos_profile())

    def _on_diag(self, m) -> None:
        for st in m.status:
            if st.name == BRIDGE_NODE:
                for kv in st.values:
                    if kv.key == "late_commands" and kv.value.isdigit():
                        self.late_commands = int(kv.value)

    def take_minute(self, settle_s: float) -> List[Optional[float]]:
        """Latencies [ms] (None = no command) of the frames received more than settle_s ago; they
        are forgotten afterwards (bounded memory over a long soak)."""
        cut = time.monotonic() - settle_s
        out = []
        for s in [s for s, t in self.state_at.items() if t < cut]:
            t = self.state_at.pop(s)
            c = self.cmd_at.pop(s, None)
            out.append(None if c is None else (c - t) * 1e3)
        for s in [s for s, t in self.cmd_at.items() if t < cut - 5.0]:   # commands of frames not seen
            self.cmd_at.pop(s)
        return out


def _minute_row(minute: int, lat: List[Optional[float]], frame_ms: float, rss: Dict[str, float],
                cpu_pct: Dict[str, float], late: int) -> Dict:
    got = np.array([x for x in lat if x is not None], dtype=float)
    missing = sum(x is None for x in lat)
    pct = (lambda q: round(float(np.percentile(got, q)), 2)) if got.size else (lambda q: None)
    return {"minute": minute, "frames": len(lat), "missing_commands": missing,
            "deadline_misses": int((got > frame_ms).sum()) + missing,
            "misses_over_100ms": int((got > MISS_MS).sum()) + missing,
            "latency_ms": {"p50": pct(50), "p95": pct(95), "p99": pct(99),
                           "max": round(float(got.max()), 2) if got.size else None},
            "bridge_late_commands": late, "rss_mb": rss, "cpu_pct": cpu_pct}


def summarise_soak(minutes: List[Dict], growth_from: int) -> Dict:
    """Per node: RSS at minute `growth_from` and at the last minute, growth [%]; total misses over
    MISS_MS; per-minute p99 range (after the first minute, which includes start-up)."""
    whole = [m for m in minutes if not m.get("partial")]
    minutes = whole or minutes         # a part-minute at the end only counts when there is nothing else
    out: Dict = {"minutes": len(minutes)}
    if not minutes:
        return out
    first = next((m for m in minutes if m["minute"] >= growth_from), minutes[0])
    last = minutes[-1]
    growth = {}
    for n, v in last["rss_mb"].items():
        a = first["rss_mb"].get(n)
        if a:
            growth[n] = {"rss_mb_from": round(a, 1), "rss_mb_to": round(v, 1), "growth_pct": round((v - a) / a * 100, 2)}
    out["rss_growth"] = growth
    out["rss_growth_from_minute"] = first["minute"]
    out["max_rss_growth_pct"] = max((g["growth_pct"] for g in growth.values()), default=None)
    out["frames"] = int(sum(m["frames"] for m in minutes))
    out["misses_over_100ms"] = int(sum(m["misses_over_100ms"] for m in minutes))
    out["deadline_misses"] = int(sum(m["deadline_misses"] for m in minutes))
    p99 = [m["latency_ms"]["p99"] for m in minutes[1:] if m["latency_ms"]["p99"] is not None]
    if p99:
        out["p99_per_minute_ms"] = {"min": min(p99), "median": float(np.median(p99)), "max": max(p99)}
    return out


def bench_soak(scenario: str, policy: str, minutes: float, seed_start: int = 900_000, sample_s: float = 5.0,
               rtf: float = 1.0, growth_from: int = 5, log=print, extra_args: Optional[List[str]] = None) -> Dict:
    import rclpy

    from .launcher import node_pids, start_launcher, stop_process, use_graph_env

    use_graph_env()
    frame_ms = 100.0 / rtf
    rclpy.init()
    node = rclpy.create_node(f"bench_soak_{os.getpid()}")
    obs = _Observer(node)
    rows: List[Dict] = []
    samples: List[Dict] = []
    with tempfile.TemporaryDirectory(prefix="bench_soak_") as tmpd:
        tmp = Path(tmpd)
        over = tmp / "over.yaml"
        over.write_text(f"{BRIDGE_NODE}:\n  ros__parameters:\n    real_time_factor: {rtf}\n")
        p, lines = start_launcher(["--scenario", scenario, "--policy", policy, "--episodes", "100000",
                                   "--seed-start", str(seed_start), "--json", str(tmp / "out.json"),
                                   "--params-file", str(over), "--mode", "real_time", "--log-dir", str(tmp / "logs"),
                                   *(extra_args or [])])
        try:
            while p.poll() is None and not obs.state_at:       # start-up: until the first frame
                rclpy.spin_once(node, timeout_sec=0.05)
            t0 = time.monotonic()
            next_sample, next_minute, minute = t0, t0 + 60.0, 0
            cpu_prev: Dict[str, tuple] = {}
            end = t0 + minutes * 60.0
            while p.poll() is None and time.monotonic() < end + 2.0:
                rclpy.spin_once(node, timeout_sec=0.02)
                now = time.monotonic()
                if now >= next_sample:
                    next_sample += sample_s
                    s = {"t_s": round(now - t0, 1), "rss_mb": {}, "cpu_pct": {}}
                    for n, pid in node_pids(lines).items():
                        r, c = rss_mb(pid), cpu_s(pid)
                        if r is not None:
                            s["rss_mb"][n] = round(r, 2)
                        if c is not None:
                            if n in cpu_prev and cpu_prev[n][2] == pid:
                                s["cpu_pct"][n] = round((c - cpu_prev[n][1]) / (now - cpu_prev[n][0]) * 100, 1)
                            cpu_prev[n] = (now, c, pid)
                    samples.append(s)
                if now >= next_minute and now <= end + 1.0:
                    last = samples[-1] if samples else {"rss_mb": {}, "cpu_pct": {}}
                    row = _minute_row(minute, obs.take_minute(settle_s=1.0), frame_ms, last["rss_mb"],
                                      last["cpu_pct"], obs.late_commands)
                    rows.append(row)
                    log(f"minute {minute}: {row['frames']} frames, p50 {row['latency_ms']['p50']} ms, p99 "
                        f"{row['latency_ms']['p99']} ms, max {row['latency_ms']['max']} ms, misses >100 ms "
                        f"{row['misses_over_100ms']}, RSS " + ", ".join(f"{n.replace('_node', '')} {v:.0f}"
                                                                        for n, v in sorted(row['rss_mb'].items())))
                    minute += 1
                    next_minute += 60.0
            rest = obs.take_minute(settle_s=0.5)    # the part of a minute after the last whole one
            if rest:
                last = samples[-1] if samples else {"rss_mb": {}, "cpu_pct": {}}
                rows.append(dict(_minute_row(minute, rest, frame_ms, last["rss_mb"], last["cpu_pct"],
                                             obs.late_commands), partial=True))
        finally:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)       # the launcher writes the finished episodes
                try:
                    p.wait(timeout=60)
                except subprocess.TimeoutExpired:
                    pass
            stop_process(p, timeout=20)
            node.destroy_node()
            rclpy.try_shutdown()
        rec = json.loads((tmp / "out.json").read_text()) if (tmp / "out.json").is_file() else {}
    outcomes: Dict[str, int] = {}
    for d in rec.get("episodes_detail", []):
        outcomes[d["outcome"]] = outcomes.get(d["outcome"], 0) + 1
    return {"benchmark": "soak", "scenario": scenario, "policy": policy, "minutes": minutes,
            "real_time_factor": rtf, "seed_start": seed_start, "sample_s": sample_s, "frame_ms": frame_ms,
            "miss_ms": MISS_MS, "launcher_rc": p.returncode, "episodes": rec.get("episodes"),
            "outcomes": outcomes, "restarts": rec.get("graph", {}).get("restarts"),
            "takeovers": rec.get("graph", {}).get("takeovers"),
            "per_minute": rows, "samples": samples, "summary": summarise_soak(rows, growth_from)}


def plot_soak(rec: Dict, png: str) -> None:
    """RSS of every node against time, and per-minute latency p50 / p99 / max with the misses."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..core.files import atomic_write_bytes

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    nodes = sorted({n for s in rec["samples"] for n in s["rss_mb"]})
    for n in nodes:
        pts = [(s["t_s"] / 60.0, s["rss_mb"][n]) for s in rec["samples"] if n in s["rss_mb"]]
        a1.plot(*zip(*pts), label=n)
    a1.set_ylabel("RSS [MiB]")
    a1.legend(fontsize=7, ncol=2)
    a1.set_title(f"soak: {rec['policy']}, {rec['scenario']}, {rec['minutes']} min real time, "
                 f"{rec.get('episodes')} episodes")
    m = [r["minute"] + 0.5 for r in rec["per_minute"]]
    for q, style in (("p50", "-"), ("p99", "-"), ("max", ":")):
        a2.plot(m, [r["latency_ms"][q] for r in rec["per_minute"]], style, marker="o", ms=3, label=q)
    a2.axhline(rec["miss_ms"], color="r", lw=0.8, label=f"{rec['miss_ms']:.0f} ms")
    a2.set_yscale("log")
    a2.set_ylabel("cycle latency [ms]")
    a2.set_xlabel("minute")
    miss = sum(r["misses_over_100ms"] for r in rec["per_minute"])
    a2.legend(fontsize=7, title=f"misses > {rec['miss_ms']:.0f} ms: {miss}", title_fontsize=7)
    fig.tight_layout()
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(png, buf.getvalue())
