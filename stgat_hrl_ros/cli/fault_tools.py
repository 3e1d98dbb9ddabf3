"""`stgat-hrl bench faults`: fault injection into the node graph (the library: ros/faults.py).

    stgat-hrl bench faults --scenario fiveway --policy classical --faults-per-node 60 --jobs 6 \
        --json results/faults/fiveway-classical.json
    stgat-hrl bench faults-control --record results/faults/fiveway-classical.json   # the same seeds, no faults
    stgat-hrl bench outage --scenario roundabout --policy gat-hrl --seeds 30 --workers 2 \
        --json results/outage/roundabout-gat-hrl.json      # the MRM's variants in-process (ros/outage.py)
"""
from __future__ import annotations

import argparse

from ..config import DEFAULT_POLICY, GRAPH_POLICIES, SCENARIOS, VALIDATION_SEED_START


def register_bench(bench_sub: argparse._SubParsersAction) -> None:
    p = bench_sub.add_parser("faults", help="kill / freeze each node of the real-time graph in turn while it drives; "
                                            "braking time, speed rise, outcomes with and without the faults")
    p.add_argument("--scenario", default="fiveway", choices=SCENARIOS)
    p.add_argument("--policy", default=DEFAULT_POLICY, choices=GRAPH_POLICIES)
    p.add_argument("--faults-per-node", type=int, default=2, help="faults per node (at least; whole rounds of the "
                                                                  "12-fault rotation)")
    p.add_argument("--jobs", type=int, default=1, help="graphs run in parallel, each in its own ROS domain "
                                                       "(a real-time graph takes about a fifth of a core)")
    p.add_argument("--seed-start", type=int, default=760_000, help="shard j drives seeds from seed-start + 10000 j")
    p.add_argument("--time-limit-s", type=float, default=120.0, help="[s sim] episode time limit")
    p.add_argument("--first-fault", type=float, nargs=2, default=(3.0, 8.0), metavar=("T_MIN", "T_MAX"),
                   help="[s sim] an episode's first fault, uniform in this window (seeded per episode)")
    p.add_argument("--fault-gap", type=float, nargs=2, default=(4.0, 8.0), metavar=("G_MIN", "G_MAX"),
                   help="[s sim] each further fault this long after the graph recovered from the previous one")
    p.add_argument("--bridge-kills", type=int, default=1, help="single-episode runs whose bridge is killed")
    p.add_argument("--real-time-factor", type=float, default=1.0)
    p.add_argument("--warm-standby", action="store_true", help="the graphs keep a warm standby per stage node "
                                                                "(stgat-hrl-launch --warm-standby), recorded")
    p.add_argument("--json", required=True, help="write the record here (atomically)")
    p.set_defaults(func=run)
    c = bench_sub.add_parser("faults-control", help="drive a fault campaign's seeds again through the same real-time "
                                                    "graph without faults and add those outcomes to its record")
    c.add_argument("--record", required=True, help="a `bench faults` record")
    c.add_argument("--json", default="", help="write the record with the control here (default: over --record, "
                                              "atomically)")
    c.set_defaults(func=run_control)
    r = bench_sub.add_parser("restart", help="how long a killed stage node is gone, with and without the launcher's "
                                             "warm standbys (one run, both configurations)")
    r.add_argument("--scenario", default="fiveway", choices=SCENARIOS)
    r.add_argument("--policy", default=DEFAULT_POLICY, choices=GRAPH_POLICIES)
    r.add_argument("--kills", type=int, default=3, help="kills per stage node and configuration")
    r.add_argument("--json", required=True, help="write the record here (atomically)")
    r.set_defaults(func=run_restart)
    o = bench_sub.add_parser("outage", help="in-process: the stack's commands lost for a while at moment after moment "
                                            "of each episode, the bridge's watchdog driving; MRM variants compared")
    o.add_argument("--scenario", default="roundabout", choices=SCENARIOS)
    o.add_argument("--policy", default=DEFAULT_POLICY, choices=GRAPH_POLICIES)
    o.add_argument("--seeds", type=int, default=30)
    o.add_argument("--seed-start", type=int, default=VALIDATION_SEED_START, help="validation seeds by default")
    o.add_argument("--outage-s", type=float, default=3.0, help="[s sim] how long the commands are lost")
    o.add_argument("--every-s", type=float, default=4.0, help="[s sim] one outage moment every this long")
    o.add_argument("--first-s", type=float, default=2.0, help="[s sim] the first outage moment")
    o.add_argument("--time-limit-s", type=float, default=None, help="[s sim] (default: the scenario's)")
    o.add_argument("--variant", action="append", default=None, help="MRM variant (repeatable; default: all of "
                                                                      "ros.outage.VARIANTS)")
    o.add_argument("--workers", type=int, default=1, help="Ray workers (1: in this process)")
    o.add_argument("--json", required=True, help="write the record here (atomically)")
    o.set_defaults(func=run_outage)


def run_outage(args) -> int:
    from ..core.files import atomic_write_json
    from ..ros.outage import VARIANTS, bench_outage

    try:
        rec = bench_outage(args.scenario, args.policy, args.seeds, args.seed_start, args.outage_s, args.every_s,
                           first_s=args.first_s, time_limit_s=args.time_limit_s, workers=args.workers,
                           variants=args.variant or tuple(VARIANTS))
    except ValueError as e:
        raise SystemExit(f"stgat-hrl bench outage: {e}")
    atomic_write_json(args.json, rec)
    for name, g in rec["summary"].items():
        print(f"{name:12s} outages {g['outages']:4d}  outcomes {g['outcomes']}  plain successes that collide "
              f"{len(g['success_to_collision'])} (near the outage {len(g['success_to_collision_near'])})  "
              f"rolled clear {g['cleared_zone']}")
    print(f"wrote {args.json}")
    return 0


def run_control(args) -> int:
    import json

    from ..core.files import atomic_write_json
    from ..ros.faults import control_faults
    from ..ros.launcher import interrupt_on_stop_signals

    try:
        with open(args.record) as fh:
            rec = json.load(fh)
        interrupt_on_stop_signals()
        out = control_faults(rec)
    except (OSError, ValueError) as e:
        raise SystemExit(f"stgat-hrl bench faults-control: {args.record}: {e}")
    atomic_write_json(args.json or args.record, out)
    c = out["control"]["summary"]
    print(f"{c['episodes_compared']} episodes compared; fault-free graph -> with faults {c['graph_without_to_with']}; "
          f"in-process -> fault-free graph {c['inprocess_to_graph_without']}")
    print(f"wrote {args.json or args.record}")
    return 0


def run_restart(args) -> int:
    from ..core.files import atomic_write_json
    from ..ros.launcher import interrupt_on_stop_signals
    from ..ros.restart_bench import bench_restart, format_restart

    if args.kills < 1:
        raise SystemExit("--kills must be >= 1")
    interrupt_on_stop_signals()
    rec = bench_restart(args.scenario, args.policy, args.kills)
    atomic_write_json(args.json, rec)
    print(format_restart(rec))
    print(f"wrote {args.json}")
    return 0


def run(args) -> int:
    from ..core.files import atomic_write_json
    from ..ros.launcher import interrupt_on_stop_signals
    from ..ros.faults import bench_faults

    interrupt_on_stop_signals()      # SIGTERM stops the graphs this bench started, as Ctrl-C does
    rec = bench_faults(args.scenario, args.policy, args.faults_per_node, args.seed_start, args.time_limit_s,
                       first=args.first_fault, gap=args.fault_gap, rtf=args.real_time_factor, jobs=args.jobs,
                       bridge_kills=args.bridge_kills, warm_standby=args.warm_standby)
    atomic_write_json(args.json, rec)
    s = rec["summary"]
    for key, g in sorted(s["per_kind"].items()):
        b, r, gap = g["brake_sim_s"], g["speed_rise"], g["takeover_gap_sim_s"]
        print(f"{key:28s} faults {g['faults']:3d}  braking max {b['max']} s sim (median {b['median']})  "
              f"no braking seen {g['no_brake_seen']}  speed rise max {r['max']}  take-over gap max {gap['max']}")
    print(f"faults per node {s['faults_per_node']}; outcomes without -> with {s['outcome_without_to_with']}")
    print(f"collisions with the faults where the seed succeeds without: {len(s['collision_with_faults_success_without'])}"
          f" {s['collision_with_faults_success_without']}")
    print(f"stage faults: braking max {s['stage_faults_brake_sim_s_max']} s sim, no braking seen "
          f"{s['stage_faults_no_brake_seen']}; take-over gap max {s['takeover_gap_sim_s_max']} s; speed rise max "
          f"{s['speed_rise_max']} m/s; bridge kills {[(b['launcher_rc'], b['nodes_left_running']) for b in rec['bridge_kills']]}")
    print(f"wrote {args.json}")
    return 0
