"""The measurements of `stgat-hrl bench graph` (cli/graph_tools.py): one rclpy round trip between
two processes (the machine's floor for one hop), the classical stack's per-frame time in-process,
and the node graph's frame-to-command latency with the bridge's interleaved in-process baseline."""
from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path
from typing import Dict, List

import numpy as np

from ..config import BRIDGE_NODE, PREDICTION_NODE


def percentiles(a: List[float]) -> Dict[str, float]:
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
    floor for one hop, to read the graph numbers against (about 0.3 ms p50 on an idle development machine).
    dataloop: both ends on ros/dataloop.py's wait set instead of rclpy's executor -- the floor
    the graph's nodes run on (the container layout makes two one-way trips per frame)."""
    import subprocess
    import sys

    import rclpy
    from std_msgs.msg import Header

    from .dataloop import LoopNode, data_loop
    from .launcher import graph_env, stop_process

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
    return percentiles(lat) if lat else {"p50_ms": float("nan"), "p99_ms": float("nan"), "n": 0}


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
    from .launcher import run_graph

    with tempfile.TemporaryDirectory(prefix="bench_graph_") as tmp:
        lat = Path(tmp) / "latency.json"
        rec = run_graph(scenario, "classical", len(seeds), seeds[0], str(Path(tmp) / "eval.json"), vehicles=vehicles,
                        overrides={BRIDGE_NODE: {"latency_log": str(lat), "latency_baseline": True},
                                   PREDICTION_NODE: {"marker_period": 0}},
                        camera=False, log_dir=log_dir, verbose=False, container=container)
        data = json.loads(lat.read_text())
    return {"latency_ms": data["latency_ms"], "in_process_ms": data["in_process_ms"],
            "in_process_mismatches": data["in_process_mismatches"], "record": rec}
