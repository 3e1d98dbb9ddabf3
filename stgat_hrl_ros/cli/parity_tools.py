"""`stgat-hrl bench parity`: the node graph (synchronous mode) or the Ray backend against the
in-process run of the same seeds in this process (the library: evaluation/parity.py).

    stgat-hrl bench parity --scenario fiveway --policy gat-hrl --episodes 50 --against graph \
        --json results/parity/fiveway-gat-hrl-graph.json
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from ..config import BRIDGE_NODE, DEFAULT_POLICY, GRAPH_POLICIES, SCENARIOS, TEST_SEED_START


def register_bench(bench_sub: argparse._SubParsersAction) -> None:
    p = bench_sub.add_parser("parity", help="graph or Ray backend vs in-process, episode for episode (outcome, sim "
                                            "time, steps; command sha256 for the graph)")
    p.add_argument("--scenario", default="fiveway", choices=SCENARIOS)
    p.add_argument("--policy", default=DEFAULT_POLICY, choices=GRAPH_POLICIES)
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--seed-start", type=int, default=TEST_SEED_START)
    p.add_argument("--time-limit-s", type=float, default=None, help="[s sim] (default: the scenario's)")
    p.add_argument("--against", choices=("graph", "ray"), required=True)
    p.add_argument("--workers", type=int, default=2, help="Ray workers (--against ray)")
    p.add_argument("--json", required=True, help="write the comparison here (atomically)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..core.files import atomic_write_json
    from ..evaluation.parity import compare, in_process
    from ..ros.launcher import interrupt_on_stop_signals

    interrupt_on_stop_signals()      # SIGTERM stops the graph this bench started, as Ctrl-C does

    if args.episodes < 1:
        raise SystemExit("--episodes must be >= 1")
    seeds = list(range(args.seed_start, args.seed_start + args.episodes))
    t0 = time.time()
    ref = in_process(args.scenario, args.policy, seeds, args.time_limit_s)
    t_ref = time.time() - t0
    t0 = time.time()
    if args.against == "graph":
        from ..ros.launcher import run_graph

        over = {} if args.time_limit_s is None else {BRIDGE_NODE: {"time_limit_s": args.time_limit_s}}
        with tempfile.TemporaryDirectory(prefix="bench_parity_") as tmp:
            rec = run_graph(scenario=args.scenario, policy=args.policy, episodes=args.episodes,
                            seed_start=args.seed_start, json_path=str(Path(tmp) / "graph.json"), overrides=over,
                            verbose=False)
        res = compare(ref, rec["episodes_detail"], rec["graph"]["command_sha256"])
        res["sync_timeouts"] = rec["graph"].get("sync_timeouts")
    else:
        from ..evaluation.runner import evaluate

        rec = evaluate(args.scenario, args.policy, args.episodes, args.seed_start, workers=args.workers,
                       time_limit_s=args.time_limit_s, backend="ray", progress=False)
        res = compare(ref, rec["episodes_detail"])
    out = {"benchmark": "parity", "scenario": args.scenario, "policy": args.policy, "against": args.against,
           "seed_start": args.seed_start, "time_limit_s": rec.get("time_limit_s"), "weights": rec.get("weights"),
           "wall_s": {"in_process": round(t_ref, 1), args.against: round(time.time() - t0, 1)},
           "outcomes": {o: sum(d["outcome"] == o for d in ref) for o in sorted({d["outcome"] for d in ref})}, **res}
    atomic_write_json(args.json, out)
    print(f"{args.policy} {args.scenario}, {args.episodes} seeds from {args.seed_start}: {res['equal']}/{res['episodes']}"
          f" episodes equal to in-process ({args.against}{', command digests too' if res['digests_compared'] else ''});"
          f" differ {[d['seed'] for d in res['differ']]} missing {res['missing']}")
    print(f"wrote {args.json}")
    return 0 if res["equal"] == res["episodes"] else 1
