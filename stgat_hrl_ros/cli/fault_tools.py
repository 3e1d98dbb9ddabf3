"""`stgat-hrl bench faults`: fault injection into the node graph (the library: ros/faults.py).

    stgat-hrl bench faults --scenario fiveway --episodes 12 --policy classical --json results/faults/x.json
"""
from __future__ import annotations

import argparse

from ..config import DEFAULT_POLICY, GRAPH_POLICIES, SCENARIOS


def register_bench(bench_sub: argparse._SubParsersAction) -> None:
    p = bench_sub.add_parser("faults", help="kill / freeze each node of the real-time graph in turn; braking time, "
                                            "speed rise, outcomes with and without the fault")
    p.add_argument("--scenario", default="fiveway", choices=SCENARIOS)
    p.add_argument("--policy", default=DEFAULT_POLICY, choices=GRAPH_POLICIES)
    p.add_argument("--episodes", type=int, default=12, help="faults (episode i: node i mod 6; kill, then freeze, "
                                                            "in blocks of 6)")
    p.add_argument("--seed-start", type=int, default=760_000)
    p.add_argument("--time-limit-s", type=float, default=20.0, help="[s sim] episode time limit")
    p.add_argument("--fault-window", type=float, nargs=2, default=(3.0, 10.0), metavar=("T_MIN", "T_MAX"),
                   help="[s sim] the fault's moment, uniform in this window (seeded per episode)")
    p.add_argument("--real-time-factor", type=float, default=1.0)
    p.add_argument("--json", required=True, help="write the record here (atomically)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..core.files import atomic_write_json
    from ..ros.faults import bench_faults

    rec = bench_faults(args.scenario, args.policy, args.episodes, args.seed_start, args.time_limit_s,
                       t_min=args.fault_window[0], t_max=args.fault_window[1], rtf=args.real_time_factor)
    atomic_write_json(args.json, rec)
    for key, g in sorted(rec["summary"].items()):
        print(f"{key:28s} faults {g['faults']:3d}  braking max {g['brake_sim_s_max']} s sim / "
              f"{g['brake_wall_s_max']} s wall  speed rise max {g['speed_rise_max']}  outcomes {g['outcomes']} "
              f"(without: {g['baseline_outcomes']})  restarts {g['restarts']}  take-overs {g['takeovers']}")
    print(f"wrote {args.json}")
    return 0
