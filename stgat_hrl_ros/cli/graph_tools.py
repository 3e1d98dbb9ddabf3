"""`stgat-hrl bench graph`: latency of the ROS 2 node graph next to the same pipeline in-process.

Graph latency = from the bridge publishing frame k (/sim/objects + /sim/ego/state) to the
command stamped k arriving back in the bridge (both read from one process's perf_counter),
through perception -> prediction -> planner -> risk -> controller, each a separate process
(`--layout processes`) or the five in one container process (`--layout container`).
In-process latency = `ClassicalStack.act(obs)` on the same frames (same seeds, same vehicles; the
graph reproduces those episodes bit for bit, so both sides see identical inputs), measured twice:
alone in this process before the graph runs, and interleaved -- the bridge calls its own
in-process copy of the stack on every frame just before publishing it (`latency_baseline`), so
both numbers of a ratio are sampled under the same machine load, frame by frame (the development machine's speed
drifts by up to 1.7x between runs a minute apart). The ratios use the interleaved baseline; the
bridge also counts frames where the in-process command differs from the graph's (must be 0).
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path
from typing import Dict, List

import numpy as np

from ..config import SCENARIOS

TARGETS = {"p50_ms": 3.0, "p99_ms": 10.0, "ratio": 1.5}


def register_bench(bench_sub: argparse._SubParsersAction) -> None:
    p = bench_sub.add_parser("graph", help="node-graph frame latency vs the same pipeline in-process")
    p.add_argument("--scenario", default=SCENARIOS[0], choices=SCENARIOS)
    p.add_argument("--vehicles", type=int, default=20)
    p.add_argument("--frames", type=int, default=1000, help="at least this many frames (whole episodes)")
    p.add_argument("--seed-start", type=int, default=0)
    p.add_argument("--json", default=None, help="write the numbers here")
    p.add_argument("--log-dir", default=None, help="node logs of the graph run")
    p.add_argument("--layout", default="processes", choices=("processes", "container", "both"),
                   help="processes: six node processes (the default graph); container: the five stage nodes in "
                        "one process (stgat-hrl-launch --container)")
    p.set_defaults(func=run)


def _pct(a: List[float]) -> Dict[str, float]:
    x = np.asarray(a, dtype=np.float64)
    return {"p50_ms": float(np.percentile(x, 50)), "p99_ms": float(np.percentile(x, 99)),
            "mean_ms": float(x.mean()), "n": int(x.size)}


_ECHO = """
import sys
import rclpy
from std_msgs.msg import Header
rclpy.init()
if sys.argv[1] == "loop":
    from stgat_hrl_ros.ros.dataloop import LoopNode, data_loop
    n = LoopNode('bench_graph_echo', start_parameter_services=False)
    pub = n.create_publisher(Header, '/bench_graph/pong', 10)
    data_loop().subscribe(n, Header, '/bench_graph/ping', pub.publish, 10)
    spin = data_loop().spin
else:
    n = rclpy.create_node('bench_graph_echo')
    pub = n.create_publisher(Header, '/bench_graph/pong', 10)
    n.create_subscription(Header, '/bench_graph/ping', pub.publish, 10)
    spin = lambda: rclpy.spin(n)
try:
    spin()
except BaseException:
    pass
"""


def round_trip_baseline(n: int = 300, dataloop: bool = False) -> Dict[str, float]:
    """One rclpy round trip between two processes right now (header-only message): the machine's
    floor for one hop, to read the graph numbers against (0.34 ms p50 on an idle machine).
    dataloop: both ends on ros/dataloop.py's wait set instead of rclpy's executor -- the floor
    the graph's nodes run on (the container layout makes two one-way trips per frame)."""
    import subprocess
    import sys

    import rclpy
    from std_msgs.msg import Header

    from ..ros.dataloop import LoopNode, data_loop
    from ..ros.launcher import graph_env, stop_process

    echo = subprocess.Popen([sys.executable, "-c", _ECHO, "loop" if dataloop else "executor"], env=graph_env(),
                            start_new_session=True)
    rclpy.init()
    got: List[float] = []
    lat: List[float] = []
    on_pong = lambda m: got.append(time.perf_counter())  # noqa: E731
    if dataloop:
        node = LoopNode("bench_graph_ping", start_parameter_services=False)
        data_loop().subscribe(node, Header, "/bench_graph/pong", on_pong, 10)
        spin = data_loop().spin_once
    else:
        node = rclpy.create_node("bench_graph_ping")
        node.create_subscription(Header, "/bench_graph/pong", on_pong, 10)
        spin = lambda t: rclpy.spin_once(node, timeout_sec=t)  # noqa: E731
    try:
        pub = node.create_publisher(Header, "/bench_graph/ping", 10)
        end = time.monotonic() + 60
        while (pub.get_subscription_count() == 0 or node.count_publishers("/bench_graph/pong") == 0) \
                and time.monotonic() < end:
            spin(0.05)
        t_settle = time.monotonic() + 0.5
        while time.monotonic() < t_settle:
            spin(0.05)
        for _ in range(n):
            k, t0 = len(got), time.perf_counter()
            pub.publish(Header())
            deadline = time.monotonic() + 2.0
            while len(got) == k and time.monotonic() < deadline:
                spin(0.1)
            if len(got) > k:
                lat.append((got[-1] - t0) * 1e3)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        stop_process(echo)
    return _pct(lat) if lat else {"p50_ms": float("nan"), "p99_ms": float("nan"), "n": 0}


def in_process(scenario: str, vehicles: int, frames: int, seed_start: int):
    """Per-frame `ClassicalStack.act` times [ms] over whole episodes until >= frames; the seeds used."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from ..drivers.classical import ClassicalStack
    from ..sim import make_env

    env = make_env(scenario, vehicles=vehicles)
    times: List[float] = []
    seeds: List[int] = []
    seed = seed_start
    while len(times) < frames:
        drv = ClassicalStack(scenario=scenario, sensor="front")
        obs, info = env.reset(seed=seed)
        drv.reset(info["route"], seed)
        while True:
            t0 = time.perf_counter()
            cmd = drv.act(obs)
            times.append((time.perf_counter() - t0) * 1e3)
            obs, _, term, trunc, info = env.step(cmd)
            if term or trunc:
                break
        seeds.append(seed)
        seed += 1
    env.close()
    return times, seeds


def graph(scenario: str, vehicles: int, seeds: List[int], log_dir=None, container: bool = False) -> Dict:
    from ..ros.launcher import run_graph

    with tempfile.TemporaryDirectory(prefix="bench_graph_") as tmp:
        lat = Path(tmp) / "latency.json"
        rec = run_graph(scenario, "classical", len(seeds), seeds[0], str(Path(tmp) / "eval.json"), vehicles=vehicles,
                        overrides={"sim_bridge_node": {"latency_log": str(lat), "latency_baseline": True},
                                   "prediction_node": {"marker_period": 0}},
                        camera=False, log_dir=log_dir, verbose=False, container=container)
        data = json.loads(lat.read_text())
    return {"latency_ms": data["latency_ms"], "in_process_ms": data["in_process_ms"],
            "in_process_mismatches": data["in_process_mismatches"], "record": rec}


def run(args: argparse.Namespace) -> int:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from ..ros.launcher import graph_env

    os.environ["ROS_DOMAIN_ID"] = graph_env()["ROS_DOMAIN_ID"]  # one domain for the whole bench
    rtt = round_trip_baseline()
    rtt_loop = round_trip_baseline(dataloop=True)
    t_in, seeds = in_process(args.scenario, args.vehicles, args.frames, args.seed_start)
    rin = _pct(t_in)
    layouts = ("processes", "container") if args.layout == "both" else (args.layout,)
    out = {"scenario": args.scenario, "vehicles": args.vehicles, "seeds": seeds, "in_process": rin,
           "targets": TARGETS, "cpu_count": os.cpu_count(), "round_trip_baseline": rtt,
           "round_trip_baseline_dataloop": rtt_loop}
    print(f"bench graph: {args.scenario}, {args.vehicles} vehicles, seeds {seeds[0]}..{seeds[-1]} "
          f"({len(seeds)} episodes), cpu cores {os.cpu_count()}")
    print(f"  in-process ClassicalStack.act(obs), alone:           p50 {rin['p50_ms']:7.3f} ms  p99 "
          f"{rin['p99_ms']:7.3f} ms  (n = {rin['n']})")
    for lay in layouts:
        g = graph(args.scenario, args.vehicles, seeds, args.log_dir, container=(lay == "container"))
        rg, rb = _pct(g["latency_ms"]), _pct(g["in_process_ms"])
        ratio = {"p50": rg["p50_ms"] / rb["p50_ms"], "p99": rg["p99_ms"] / rb["p99_ms"]}
        out[f"graph_{lay}"] = dict(rg, ratio=ratio, in_process_interleaved=rb,
                                   ratio_vs_alone={"p50": rg["p50_ms"] / rin["p50_ms"],
                                                   "p99": rg["p99_ms"] / rin["p99_ms"]},
                                   in_process_mismatches=g["in_process_mismatches"],
                                   sync_timeouts=g["record"]["graph"]["sync_timeouts"],
                                   outcomes=[d["outcome"] for d in g["record"]["episodes_detail"]])
        print(f"  graph ({lay:9s}) frame k published -> command k: p50 {rg['p50_ms']:7.3f} ms  p99 "
              f"{rg['p99_ms']:7.3f} ms  (n = {rg['n']}, sync timeouts {g['record']['graph']['sync_timeouts']})")
        print(f"    in-process, interleaved in the bridge:             p50 {rb['p50_ms']:7.3f} ms  p99 "
              f"{rb['p99_ms']:7.3f} ms  (n = {rb['n']}, commands differing {g['in_process_mismatches']})"
              f"  ratio p50 {ratio['p50']:.2f}  p99 {ratio['p99']:.2f}")
    print(f"  targets: p50 <= {TARGETS['p50_ms']} ms, p99 <= {TARGETS['p99_ms']} ms, ratio <= {TARGETS['ratio']}")
    load = os.getloadavg()
    out["loadavg"] = list(load)
    print(f"  machine now: one rclpy round trip p50 {rtt['p50_ms']:.3f} ms, p99 {rtt['p99_ms']:.3f} ms "
          f"(0.34 ms idle), with the nodes' DataLoop p50 {rtt_loop['p50_ms']:.3f} ms, p99 {rtt_loop['p99_ms']:.3f} ms; "
          f"load average {load[0]:.1f} on {os.cpu_count()} cores")
    # what no layout can beat: the pipeline itself plus one DDS round trip (bridge -> stages -> bridge),
    # against the interleaved in-process time of the last layout run
    base = out[f"graph_{layouts[-1]}"]["in_process_interleaved"]["p50_ms"]
    floor = (base + rtt_loop["p50_ms"]) / base
    out["ratio_floor_p50"] = floor
    print(f"  floor: in-process + one DataLoop round trip = ratio p50 {floor:.2f}")
    if args.json:
        from ..core.files import atomic_write_json

        atomic_write_json(args.json, out)
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="bench_graph", description=__doc__)
    sub = p.add_subparsers(dest="target", required=True)
    register_bench(sub)
    args = p.parse_args(["graph"] + list(argv or []))
    return run(args)
