"""`stgat-hrl evaluate`: success-rate table of a policy over seeded episodes (in-process or --graph);
`stgat-hrl table`: committed records side by side. Argument parsing and printing only: the episodes
are evaluation/runner.py's, the records, tables and plots evaluation/records.py's."""
from __future__ import annotations

import argparse

from ..config import BRIDGE_NODE, POLICIES, SCENARIOS, SENSORS, TEST_SEED_START
from ..core.files import atomic_write_json, check_writable
from ..core.prediction.context import CONTEXTS
from ..drivers.registry import AEB_HOLD_S, AEB_HOLDS, OPTION_POLICIES, RISK_PREDICTIONS, YIELD_GATE_S
from ..ros.policy_params import GRAPH_OPTIONS
from ..sim.signals import INTENTS


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("evaluate", help="run a policy over N seeded episodes and write a JSON record")
    takes = lambda key: " / ".join(OPTION_POLICIES[key])     # noqa: E731  the policies an option applies to
    p.add_argument("--scenario", required=True, choices=SCENARIOS)
    p.add_argument("--policy", required=True, choices=POLICIES)
    p.add_argument("--episodes", type=int, default=300)
    p.add_argument("--seed-start", type=int, default=TEST_SEED_START)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--vehicles", type=int, default=None, help="traffic density (concurrent vehicles)")
    p.add_argument("--sensor", choices=SENSORS, default="front")
    p.add_argument("--memory-s", type=float, default=None,
                   help="[s] track coasting of vehicles that left the view (default 2.0; 0 = the paper's camera)")
    p.add_argument("--fov-deg", type=float, default=None,
                   help="[deg] front camera field of view, in (0, 360] (default 90, the paper's camera)")
    p.add_argument("--time-limit-s", type=float, default=None,
                   help="[s] episode time limit (default: sim.DEFAULT_TIME_LIMIT_S, 120 s in both scenarios)")
    p.add_argument("--intent", choices=INTENTS, default="signal",
                   help="what the other vehicles' turn_signal (eq. 1's p) carries: signal = the indicators "
                        "they show (sim/signals.py, default), oracle = their route's turn (what they will do), "
                        "none = 0; recorded in the JSON when not signal; in-process only")
    p.add_argument("--planner-weights", help=f"{takes('planner_weights')}: another SAC planner .pt (with its .json), "
                                            "e.g. runs/<run>/weights/hrl_planner_stgat_both.pt")
    p.add_argument("--controller-weights", help=f"{takes('controller_weights')}: another WCSAC controller .pt (with its .json)")
    p.add_argument("--stgat-weights", help=f"{takes('stgat_weights')}: another ST-GAT .pt (with its .json); it must be "
                                          "the one the planner was trained on")
    p.add_argument("--flat-weights", help=f"{takes('flat_weights')}: another flat policy .pt (with its .json)")
    p.add_argument("--context", choices=CONTEXTS, help=f"{takes('context')}: the planner's c_t (default stgat)")
    p.add_argument("--risk-prediction", choices=RISK_PREDICTIONS,
                   help=f"{takes('risk_prediction')}: the risk module's predictor when it should differ from "
                        "the stack's (gat-hrl: stgat, hrl-mlp: cv)")
    p.add_argument("--pass-blocked", choices=("on", "off"), default=None,
                   help=f"{takes('pass_blocked')}: the planner's pass of a vehicle that blocks the route "
                        "lane (core.planning.blocked; default on)")
    p.add_argument("--risk-response", choices=("on", "off"), default=None,
                   help=f"{takes('risk_response')}: the risk-constrained response: also check the constant-velocity "
                        "boxes of vehicles that do not move as ST-GAT predicted (core.anomaly) and, with the AEB, "
                        "hold its brake behind a queued car (--aeb-hold queue, unless --aeb-hold says otherwise); "
                        "default off")
    p.add_argument("--aeb-hold", choices=AEB_HOLDS, default=None,
                   help=f"{takes('aeb_hold')}: hold the AEB's brake until it has been quiet "
                        f"{AEB_HOLD_S:g} s, after every act (always) or after stops behind a vehicle standing "
                        "in the ego's lane (queue); default off, queue with --risk-response on")
    p.add_argument("--yield-gate", choices=("on", "off"), default=None,
                   help=f"{takes('yield_gate')}: gap acceptance at yield lines: hold the ego short of a zone "
                        "where it must yield while going on along its route would meet a car sooner than "
                        f"{YIELD_GATE_S:g} s after the ego has cleared the junction, or a standing car "
                        "(core.control.shield.YieldGate; reads the map's yield zones); default off "
                        "(drivers.registry.YIELD_GATE_DEFAULT; docs/FINDINGS.md section 30)")
    p.add_argument("--stress", action="append", metavar="NAME[=LEVEL]",
                   help="a seeded stress (repeatable; evaluation/stress.py): traffic violators=p, hard_brake=p "
                        "[1/min], stalled=p, speeders=p; sensing noise=sigma [m], misses=p, latency=k [frames], "
                        "occlusion; recorded in the JSON as stress: {name: level}; with --graph too")
    p.add_argument("--graph", action="store_true", help="run through the ROS 2 node graph (launcher)")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="in-process episodes in local processes (--workers) or as Ray tasks")
    p.add_argument("--ray-address", default=None, help="an existing Ray cluster (default: a local one)")
    p.add_argument("--json", required=True, help="output path (written atomically)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (in-process runs)")
    p.set_defaults(func=run)
    t = sub.add_parser("table", help="print evaluation records as one table (rates re-checked against "
                                     "their episodes; no-coll. = the paper's success definition)")
    t.add_argument("--record", action="append", help="an evaluation record (repeatable; default: every "
                                                       "evaluation record in results/)")
    t.add_argument("--markdown", default=None, help="also write the records as markdown tables (docs/RESULTS.md), "
                                                   "atomically")
    t.add_argument("--png", default=None, help="also plot success / collision-free rate against the sensor's "
                                              "field of view (surround = 360 deg), a line per scenario, policy "
                                              "and time limit")
    t.set_defaults(func=run_table)


def run(args: argparse.Namespace) -> int:
    from ..core.perception.sensor import TRACK_MEMORY_S, check_front_fov
    from ..evaluation.records import format_table
    from ..evaluation.runner import EvaluationInputError, evaluate
    from ..evaluation.stress import parse_stress

    if args.episodes < 1:
        raise SystemExit("--episodes must be >= 1")
    if args.workers < 1:
        raise SystemExit(f"--workers must be >= 1, got {args.workers}")
    if args.vehicles is not None and args.vehicles < 0:
        raise SystemExit(f"--vehicles must be >= 0, got {args.vehicles}")
    try:      # the record is written at the end: a path it cannot go to would lose the whole run
        check_writable(args.json)
    except ValueError as e:
        raise SystemExit(f"--json: {e}")
    memory_s = TRACK_MEMORY_S if args.memory_s is None else args.memory_s
    if not memory_s >= 0.0:
        raise SystemExit(f"--memory-s must be >= 0 s, got {args.memory_s}")
    if args.time_limit_s is not None and not args.time_limit_s > 0.0:
        raise SystemExit(f"--time-limit-s must be > 0 s, got {args.time_limit_s}")
    if args.fov_deg is not None:
        try:
            check_front_fov(args.sensor, args.fov_deg)
        except ValueError as e:
            raise SystemExit(f"--fov-deg must be in (0, 360] with --sensor front, got {args.fov_deg} "
                             f"with --sensor {args.sensor} ({e})")
    options = {k: getattr(args, k) for k in OPTION_POLICIES if getattr(args, k) is not None}
    for key in ("pass_blocked", "risk_response", "yield_gate"):
        if key in options:
            options[key] = options[key] == "on"
    in_process_only = [k for k in options if k not in GRAPH_OPTIONS]
    if args.graph and in_process_only:
        flag = lambda k: "--" + k.replace("_", "-")       # noqa: E731
        raise SystemExit(f"{', '.join(flag(k) for k in in_process_only)}: in-process only (the graph takes "
                         f"{', '.join(flag(k) for k in GRAPH_OPTIONS)} and runs the packaged files: copy a retrained "
                         "pair into stgat_hrl_ros/weights/ to run it there)")
    try:
        stress = parse_stress(args.stress) if args.stress else None
    except ValueError as e:
        raise SystemExit(f"--stress: {e}")
    if args.graph and args.intent != "signal":
        raise SystemExit("--intent is in-process only (the graph's bridge runs the default: signal)")
    if args.graph:
        from ..ros.launcher import run_graph

        over = {} if args.time_limit_s is None else {BRIDGE_NODE: {"time_limit_s": args.time_limit_s}}
        try:
            rec = run_graph(scenario=args.scenario, policy=args.policy, episodes=args.episodes,
                            seed_start=args.seed_start, json_path=args.json, vehicles=args.vehicles,
                            sensor=args.sensor, memory_s=memory_s, overrides=over, fov_deg=args.fov_deg,
                            options={k: v for k, v in options.items() if k in GRAPH_OPTIONS}, stress=stress)
        except ValueError as e:      # an input the launcher refuses before the graph starts
            raise SystemExit(f"stgat-hrl evaluate --graph: {e}")
    else:
        try:
            rec = evaluate(args.scenario, args.policy, args.episodes, args.seed_start, workers=args.workers,
                           vehicles=args.vehicles, sensor=args.sensor, memory_s=memory_s,
                           time_limit_s=args.time_limit_s, fov_deg=args.fov_deg, backend=args.backend,
                           ray_address=args.ray_address, intent=args.intent, stress=stress,
                           progress=not args.no_progress, **options)
        except EvaluationInputError as e:    # found before the first episode; a failure inside one is a bug
            raise SystemExit(f"stgat-hrl evaluate: {e}")
    atomic_write_json(args.json, rec)
    print(format_table([rec]))
    return 0


def run_table(args: argparse.Namespace) -> int:
    from ..evaluation.records import (
        committed_faults,
        committed_records,
        committed_spread,
        committed_stalled,
        committed_sweeps,
        committed_validations,
        format_markdown,
        format_table,
        load_record,
        plot_fov,
    )

    try:
        paths = args.record or committed_records()
        recs = [load_record(p) for p in paths]
        validations = [] if args.record else committed_validations()
        faults = [] if args.record else committed_faults()
        stalled = [] if args.record else committed_stalled()
        sweeps = [] if args.record else committed_sweeps()
        spread = [] if args.record else committed_spread()
        from pathlib import Path

        md = format_markdown([(Path(p).name, r) for p, r in zip(paths, recs)], validations, faults, stalled, sweeps,
                             spread)
    except (OSError, ValueError) as e:
        raise SystemExit(f"stgat-hrl table: {e}")
    print(format_table(recs))
    if args.markdown:
        from ..core.files import atomic_write_bytes

        atomic_write_bytes(args.markdown, md.encode())
        print(f"wrote {args.markdown}")
    if args.png:
        plot_fov(recs, args.png)
        print(f"wrote {args.png}")
    return 0
