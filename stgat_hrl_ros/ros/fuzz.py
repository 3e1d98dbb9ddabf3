"""Malformed input as a benchmark (`stgat-hrl bench fuzz`).

The graph runs its episodes in synchronous mode (stgat-hrl-launch, seeds from seed_start) while
this process, an outside publisher, sends `per_topic` malformed messages to every topic a node
subscribes (FUZZ_TOPICS), one topic after another, paced at `rate_hz`. Each message is a real one
of that topic (the first the graph published, captured here) broken in one of KINDS, in turn:

- `nan`     a float of the payload set to NaN (a PointCloud2 field, a named value, a pose, a
            numeric key's value);
- `size`    the payload's size broken (PointCloud2 data short by a few bytes, one named value or
            the poses dropped, a status missing);
- `empty`   the default message of the type;
- `frame`   header.frame_id replaced;
- `layout`  the field layout changed (a PointCloud2 field renamed, a JointState name renamed, a
            route of one pose, a route key renamed);
- `future`  stamped 1,000 s after the newest frame;
- `past`    stamped at 1 ns.

Not fuzzed: /clock (the simulator's own time; every node follows it by design, a forged /clock
moves any ROS 2 node's time) and /diagnostics (the status topic every node publishes; the bridge
reads it only for start-up readiness and the record's per-node counters).

Measured: every node's rejections per topic (their /diagnostics counters, before and after),
node restarts (a crash is a restart), CPU and RSS of every node and the bridge's frame rate over a
window before the fuzz and one starting `recover_s` after it, and the command sha256 of every
episode against the same seeds driven in-process (the graph reproduces those bit for bit), so an
episode the fuzz changed shows -- counted by phase (episodes that ended before the fuzz, overlapped
it, started after it). Rejections cost CPU: while the fuzz saturates the two cores a frame's inputs
can take longer than the controller's 1 s (wall) stale timeout, and its safe brake then changes
that episode (`stale_brakes`); that is the watchdog doing its job, and the episodes after the fuzz
show whether anything was left behind.
"""
from __future__ import annotations

import copy
import json
import math
import os
import tempfile
import time
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np

from ..config import BRIDGE_NODE, CONTROLLER_NODE
from .launcher import node_pids, start_launcher, stop_process, use_graph_env
from .soak import cpu_s, rss_mb

KINDS = ("nan", "size", "empty", "frame", "layout", "future", "past")
VARIANTS = 8     # broken copies made per kind and topic (which float is NaN, which field renamed)
FUZZ_TOPICS = ("/sim/objects", "/sim/ego/state", "/sim/ego/route", "/sim/ego/route_info", "/perception/graph",
               "/prediction/trajectories", "/prediction/latent", "/planning/trajectory/points", "/risk/assessment",
               "/control/command")


def _set_stamp(m, stamp_ns: int) -> None:
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)


def malformed(base, kind: str, rng: np.random.Generator, newest_ns: int):
    """A copy of message `base` broken in `kind` (KINDS)."""
    if kind == "empty":
        return type(base)()
    m = copy.deepcopy(base)
    name = type(m).__name__
    if kind == "frame":
        m.header.frame_id = "fuzz_frame"
    elif kind == "future":
        _set_stamp(m, newest_ns + 1_000 * 1_000_000_000)
    elif kind == "past":
        _set_stamp(m, 1)
    elif name == "PointCloud2":
        if kind == "nan" and m.fields:
            data = bytearray(m.data)
            f = m.fields[int(rng.integers(len(m.fields)))]
            if len(data) >= f.offset + 8 and f.datatype == 8:       # float64
                data[f.offset:f.offset + 8] = np.float64(np.nan).tobytes()
            elif len(data) >= f.offset + 4:
                data[f.offset:f.offset + 4] = np.float32(np.nan).tobytes()
            m.data = bytes(data)
        elif kind == "size":
            m.data = bytes(m.data)[:-3] if len(m.data) > 3 else b"\x00"
        elif kind == "layout" and m.fields:
            fields = list(m.fields)
            fields[int(rng.integers(len(fields)))].name = "fuzz_field"
            m.fields = fields
    elif name == "JointState":
        pos = list(m.position)
        if kind == "nan" and pos:
            pos[int(rng.integers(len(pos)))] = math.nan
            m.position = pos
        elif kind == "size":
            m.position = pos[:-1]
        elif kind == "layout" and m.name:
            names = list(m.name)
            names[int(rng.integers(len(names)))] = "fuzz_name"
            m.name = names
    elif name == "Path":
        if kind == "nan" and m.poses:
            m.poses[int(rng.integers(len(m.poses)))].pose.position.x = math.nan
        elif kind == "size":
            m.poses = []
        elif kind == "layout" and m.poses:
            m.poses = m.poses[:1]                                # a "route" of one point
    elif name == "DiagnosticArray":
        numeric = [kv for kv in (m.status[0].values if m.status else []) if _is_number(kv.value)]
        if kind == "nan" and numeric:
            numeric[int(rng.integers(len(numeric)))].value = "nan"
        elif kind == "size":
            m.status = m.status[:1] if len(m.status) > 1 else []
            if m.status:
                m.status[0].values = m.status[0].values[:1]
        elif kind == "layout" and m.status and m.status[0].values:
            m.status[0].values[0].key = "fuzz_key"
    return m


def _is_number(v: str) -> bool:
    try:
        float(v)
    except ValueError:
        return False
    return True


class _Watcher:
    """The graph seen from outside: the first message of each fuzzed topic, the newest frame stamp,
    frames received, and every node's latest /diagnostics values."""

    def __init__(self, node):
        from . import codecs as codec
        from .codecs.primitives import header_ns

        self.base: Dict[str, object] = {}
        self.newest_ns = 0
        self.frames = 0
        self.diag: Dict[str, Dict[str, str]] = {}
        self._header_ns = header_ns
        for t in FUZZ_TOPICS:
            s = codec.schema(t)
            node.create_subscription(s.msg_class(), t, lambda m, _t=t: self._on(_t, m), s.qos_profile())
        d = codec.schema("/diagnostics")
        node.create_subscription(d.msg_class(), d.topic, self._on_diag, d.qos_profile())

    def _on(self, topic: str, m) -> None:
        if topic not in self.base:
            self.base[topic] = m
        if topic == "/sim/ego/state":
            self.frames += 1
            self.newest_ns = max(self.newest_ns, self._header_ns(m))

    def _on_diag(self, m) -> None:
        for st in m.status:
            self.diag[st.name] = {kv.key: kv.value for kv in st.values}

    def rejected(self) -> Dict[str, Dict[str, int]]:
        """{node: {topic: rejections}} from the nodes' latest /diagnostics."""
        out = {}
        for n, vals in self.diag.items():
            out[n] = {k[len("rejected/"):]: int(v) for k, v in vals.items()
                      if k.startswith("rejected/") and v.isdigit()}
        return out


def _spin(node, seconds: float) -> None:
    import rclpy

    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.01)


def _window(node, watcher: _Watcher, lines: List[str], seconds: float) -> Dict:
    """CPU [% of a core] and RSS [MiB] of every node, and frames/s, over `seconds` of spinning."""
    pids = node_pids(lines)
    c0 = {n: cpu_s(p) for n, p in pids.items()}
    f0, t0 = watcher.frames, time.monotonic()
    _spin(node, seconds)
    dt = time.monotonic() - t0
    out = {"frames_per_s": round((watcher.frames - f0) / dt, 1), "cpu_pct": {}, "rss_mb": {}}
    for n, p in pids.items():
        c1, r = cpu_s(p), rss_mb(p)
        if c0.get(n) is not None and c1 is not None:
            out["cpu_pct"][n] = round((c1 - c0[n]) / dt * 100, 1)
        if r is not None:
            out["rss_mb"][n] = round(r, 1)
    return out


def reference_digests(scenario: str, policy: str, seeds: List[int], time_limit_s: Optional[float]) -> Dict[str, str]:
    """Command sha256 per seed of the same episodes driven in-process."""
    from ..drivers.registry import make_driver
    from ..evaluation.runner import drive_episode
    from ..sim import make_env

    env = make_env(scenario, time_limit_s=time_limit_s)
    driver = make_driver(policy, scenario=scenario)
    return {str(s): drive_episode(env, driver, s, command_sha256=True)["command_sha256"] for s in seeds}


def bench_fuzz(scenario: str, policy: str, per_topic: int, episodes: int, seed_start: int = 880_000,
               rate_hz: float = 2000.0, window_s: float = 5.0, recover_s: float = 10.0,
               time_limit_s: Optional[float] = None, topics=FUZZ_TOPICS, log_dir: Optional[str] = None,
               log=print) -> Dict:
    import rclpy

    from . import codecs as codec

    use_graph_env()
    rclpy.init()
    node = rclpy.create_node(f"bench_fuzz_{os.getpid()}")
    watcher = _Watcher(node)
    pubs = {t: node.create_publisher(codec.schema(t).msg_class(), t, codec.schema(t).qos_profile()) for t in topics}
    rng = np.random.default_rng(seed_start)
    sent: Dict[str, Dict[str, int]] = {t: {k: 0 for k in KINDS} for t in topics}
    res: Dict = {"benchmark": "fuzz", "scenario": scenario, "policy": policy, "per_topic": per_topic,
                 "episodes": episodes, "seed_start": seed_start, "rate_hz": rate_hz, "kinds": list(KINDS),
                 "topics": list(topics), "window_s": window_s, "recover_s": recover_s}
    with tempfile.TemporaryDirectory(prefix="bench_fuzz_") as tmpd:
        tmp = Path(tmpd)
        over = tmp / "over.yaml"
        lines_yaml = f"{BRIDGE_NODE}:\n  ros__parameters:\n    diagnostics_period_s: 0.5\n"
        if time_limit_s:
            lines_yaml += f"    time_limit_s: {time_limit_s}\n"
        over.write_text(lines_yaml)
        p, lines = start_launcher(["--scenario", scenario, "--policy", policy, "--episodes", str(episodes),
                                   "--seed-start", str(seed_start), "--json", str(tmp / "out.json"),
                                   "--params-file", str(over), "--no-camera", "--log-dir", log_dir or str(tmp / "logs")])
        try:
            end = time.monotonic() + 240
            while p.poll() is None and time.monotonic() < end and (len(watcher.base) < len(topics)
                                                                  or not node_pids(lines)):
                rclpy.spin_once(node, timeout_sec=0.05)
            missing = [t for t in topics if t not in watcher.base]
            if missing:
                raise RuntimeError(f"no message seen on {missing} (launcher: {''.join(lines[-5:])})")
            _spin(node, 3.0)                      # every node's diagnostics at least once
            res["before"] = _window(node, watcher, lines, window_s)
            rej0 = watcher.rejected()
            t_fuzz, wall_fuzz = time.monotonic(), time.time()
            period = 1.0 / rate_hz
            for t in topics:
                # VARIANTS broken copies per kind, made before the topic's burst (a deep copy of a
                # route Path costs ms), sent in turn
                made = {k: [malformed(watcher.base[t], k, rng, watcher.newest_ns) for _ in range(VARIANTS)]
                        for k in KINDS}
                nxt = time.monotonic()
                for i in range(per_topic):
                    kind = KINDS[i % len(KINDS)]
                    pubs[t].publish(made[kind][(i // len(KINDS)) % VARIANTS])
                    sent[t][kind] += 1
                    nxt += period
                    while True:
                        rem = nxt - time.monotonic()
                        if rem <= 0:
                            break
                        rclpy.spin_once(node, timeout_sec=rem)
                log(f"fuzzed {t}: {per_topic} messages")
            res["fuzz_wall_s"] = round(time.monotonic() - t_fuzz, 1)
            res["fuzz_wall_window"] = [round(wall_fuzz, 3), round(time.time(), 3)]
            res["frames_during_fuzz"] = watcher.frames
            _spin(node, recover_s)
            res["after"] = _window(node, watcher, lines, window_s)
            _spin(node, 1.5)                      # the nodes' last diagnostics
            rej1 = watcher.rejected()
            res["rejected"] = {n: {t: rej1.get(n, {}).get(t, 0) - rej0.get(n, {}).get(t, 0) for t in topics
                                   if rej1.get(n, {}).get(t, 0) - rej0.get(n, {}).get(t, 0)}
                               for n in sorted(rej1)}
            res["still_running_at_end_of_fuzz"] = p.poll() is None
            while p.poll() is None:
                rclpy.spin_once(node, timeout_sec=0.1)
        finally:
            stop_process(p, timeout=20)
            node.destroy_node()
            rclpy.try_shutdown()
        rec = json.loads((tmp / "out.json").read_text()) if (tmp / "out.json").is_file() else {}
    res["sent"] = sent
    res["launcher_rc"] = p.returncode
    res["restarts"] = rec.get("graph", {}).get("restarts")
    res["outcomes"] = [d["outcome"] for d in rec.get("episodes_detail", [])]
    digests = rec.get("graph", {}).get("command_sha256", {})
    ref = reference_digests(scenario, policy, [int(s) for s in digests], time_limit_s)
    res["episodes_equal_to_in_process"] = sum(digests[s] == ref[s] for s in digests)
    res["episodes_differing"] = sorted(int(s) for s in digests if digests[s] != ref[s])
    # each episode against the fuzz's wall-time window (the bridge records every episode's span)
    w0, w1 = res.get("fuzz_wall_window", (math.inf, math.inf))
    phases: Dict[str, Dict[str, int]] = {}
    for ep in rec.get("graph", {}).get("episodes", []):
        phase = "before" if ep["wall_end"] < w0 else "after" if ep["wall_start"] > w1 else "during"
        d = phases.setdefault(phase, {"episodes": 0, "equal": 0})
        d["episodes"] += 1
        d["equal"] += int(digests.get(str(ep["seed"])) == ref.get(str(ep["seed"])))
    res["by_phase"] = phases
    res["stale_brakes"] = rec.get("graph", {}).get("nodes", {}).get(CONTROLLER_NODE, {}).get("stale_brakes")
    return res
