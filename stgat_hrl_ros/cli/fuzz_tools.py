"""`stgat-hrl bench fuzz`: malformed messages to every subscribed topic of a running graph;
rejections counted per node and topic, CPU / RSS / frame rate before and after, episodes against
the in-process run (the library: ros/fuzz.py).

    stgat-hrl bench fuzz --per-topic 10000 --episodes 40 --json results/fuzz/fuzz-roundabout-classical.json
"""
from __future__ import annotations

import argparse

from ..config import GRAPH_POLICIES, SCENARIOS


def register_bench(bench_sub: argparse._SubParsersAction) -> None:
    p = bench_sub.add_parser("fuzz", help="malformed messages (NaN, sizes, empty, frame, layout, stamps) to every "
                                          "subscribed topic of a running graph; rejections, CPU / RSS after, "
                                          "episodes against in-process")
    p.add_argument("--scenario", default="roundabout", choices=SCENARIOS)
    p.add_argument("--policy", default="classical", choices=GRAPH_POLICIES)
    p.add_argument("--per-topic", type=int, default=10_000, help="malformed messages per topic")
    p.add_argument("--episodes", type=int, default=40, help="episodes the graph runs (enough to outlast the fuzz)")
    p.add_argument("--seed-start", type=int, default=880_000)
    p.add_argument("--rate-hz", type=float, default=2000.0, help="messages per second (one topic at a time)")
    p.add_argument("--recover-s", type=float, default=10.0, help="[s] after the fuzz before the 'after' window")
    p.add_argument("--time-limit-s", type=float, default=None)
    p.add_argument("--log-dir", default=None, help="keep the nodes' logs here (default: a temporary folder)")
    p.add_argument("--json", required=True, help="write the record here (atomically)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..core.files import atomic_write_json
    from ..ros.fuzz import bench_fuzz

    if args.per_topic < 1 or args.episodes < 1 or not args.rate_hz > 0:
        raise SystemExit("--per-topic and --episodes must be >= 1 and --rate-hz > 0")
    rec = bench_fuzz(args.scenario, args.policy, args.per_topic, args.episodes, seed_start=args.seed_start,
                     rate_hz=args.rate_hz, recover_s=args.recover_s, time_limit_s=args.time_limit_s,
                     log_dir=args.log_dir)
    atomic_write_json(args.json, rec)
    for n, per in rec["rejected"].items():
        print(f"{n:18s} rejected " + ", ".join(f"{t} {c}" for t, c in per.items()))
    b, a = rec["before"], rec["after"]
    print(f"frames/s before {b['frames_per_s']} after {a['frames_per_s']}; CPU % before {b['cpu_pct']} after "
          f"{a['cpu_pct']}; RSS MiB before {b['rss_mb']} after {a['rss_mb']}")
    print(f"restarts {rec['restarts']}; episodes equal to in-process {rec['episodes_equal_to_in_process']}/"
          f"{len(rec['outcomes'])} (differing seeds {rec['episodes_differing']}); launcher rc {rec['launcher_rc']}")
    print("episodes equal to in-process by phase: " + ", ".join(f"{k} {v['equal']}/{v['episodes']}"
                                                                 for k, v in rec["by_phase"].items())
          + f"; controller stale brakes {rec['stale_brakes']}")
    print(f"wrote {args.json}")
    return 0
