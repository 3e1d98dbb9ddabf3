"""`stgat-hrl bench graph`: latency of the ROS 2 node graph next to the same pipeline in-process
(argparse and printing; the measurements are ros/bench_graph.py).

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
import os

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


def run(args: argparse.Namespace) -> int:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from ..ros.bench_graph import graph, in_process, percentiles, round_trip_baseline
    from ..ros.launcher import graph_env

    os.environ["ROS_DOMAIN_ID"] = graph_env()["ROS_DOMAIN_ID"]  # one domain for the whole bench
    rtt = round_trip_baseline()
    rtt_loop = round_trip_baseline(dataloop=True)
    t_in, seeds = in_process(args.scenario, args.vehicles, args.frames, args.seed_start)
    rin = percentiles(t_in)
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
        rg, rb = percentiles(g["latency_ms"]), percentiles(g["in_process_ms"])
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
          f"with the nodes' DataLoop p50 {rtt_loop['p50_ms']:.3f} ms, p99 {rtt_loop['p99_ms']:.3f} ms; "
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
