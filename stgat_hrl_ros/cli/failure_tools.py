"""`stgat-hrl collisions`, `stgat-hrl outcomes-by-entry` and `stgat-hrl time-budget` (argparse and
printing; the replays and the classification are evaluation/failures.py and evaluation/time_budget.py):

    stgat-hrl collisions --record results/eval-fiveway-gat-hrl.json [--json out.json]
    stgat-hrl collisions --record results/stress/test300/sweep-fiveway-noise.json --series gat-hrl@0.3
    stgat-hrl outcomes-by-entry --record results/eval-fiveway-gat-hrl.json [--record ...] [--json out.json]
    stgat-hrl time-budget --record results/eval-roundabout-gat-hrl-120s.json [--episodes 60] [--json out.json]
"""
from __future__ import annotations

import argparse
from typing import Optional


def _record(path: str, series: Optional[str] = None) -> dict:
    """The evaluation record at `path` (evaluation.records.load_record), or the one of `series`
    ("POLICY@LEVEL") in a stress-sweep record; exit naming what is wrong."""
    import json

    from ..evaluation.records import check_record

    try:
        with open(path) as fh:
            rec = json.load(fh)
        if isinstance(rec, dict) and rec.get("kind") == "stress-sweep":
            have = sorted(rec.get("records", {}))
            if series not in have:
                raise ValueError(f"a stress sweep: --series names one of its evaluations ({', '.join(have)})"
                                 if series is None else f"no evaluation {series!r} in this sweep ({', '.join(have)})")
            return check_record(rec["records"][series], f"{path} {series}")
        if series is not None:
            raise ValueError("--series applies to a stress-sweep record only")
        return check_record(rec, path)
    except OSError as e:
        raise SystemExit(f"--record {path}: {e.strerror or e}")
    except ValueError as e:     # not JSON, not an evaluation record, rates that are not its episodes'
        raise SystemExit(f"--record {path}: {e}")


def _source(args) -> str:
    """What the --json output names as its source: the record, and the series of a sweep."""
    return args.record if getattr(args, "series", None) is None else f"{args.record} {args.series}"


def _run(args: argparse.Namespace) -> int:
    from ..evaluation.failures import classify_collisions

    rec = _record(args.record, args.series)

    def on_row(r):
        print(f"{r['seed']}  {r['kind']:10s} t={r['t']:5.1f} s  ego {r['ego_speed']:4.1f} m/s  other "
              f"{r['other_speed']:4.1f} m/s  bearing {r['bearing_deg']:6.1f} deg  in view {r['seen_last_s']}/10 "
              f"(ever {r['seen_frames']})  {r.get('ego_route')} hit by {r.get('partner_route')} "
              f"(arm +{r.get('arm_offset')}, {'its' if r.get('partner_right_of_way') else 'not its'} right of way)")

    res = classify_collisions(rec, on_row)
    rows, counts, origins = res["collisions"], res["counts"], res["origins"]
    print(f"{rec['scenario']} {rec['policy']} ({rec.get('sensor', 'front')}): {len(rows)} collisions: {counts}; "
          f"partner's arm offset {origins['arm_offset']}, partner had right of way {origins['partner_right_of_way']}")
    if args.json:
        from ..core.files import atomic_write_json

        atomic_write_json(args.json, {"record": _source(args), **res})
    return 0


def _run_by_entry(args: argparse.Namespace) -> int:
    recs = [_record(r, args.series) for r in args.record]
    scen = {r["scenario"] for r in recs}
    if len(scen) != 1:
        raise SystemExit(f"records of one scenario please, got {sorted(scen)}")
    scenario = scen.pop()
    from ..evaluation.failures import entry_arms, outcomes_by_entry
    from ..sim.network import FIVEWAY_ARMS, FIVEWAY_MAJOR

    major = [FIVEWAY_ARMS[k] for k in FIVEWAY_MAJOR] if scenario == "fiveway" else []
    entries = entry_arms(scenario, sorted({d["seed"] for r in recs for d in r["episodes_detail"]}))
    rows = outcomes_by_entry(recs, entries, major)
    for path, r in zip(args.record, rows):
        cells = "  ".join(f"{g}: {v['success']}/{v['episodes']} = {100 * v['rate']:.2f} %" for g, v in r["groups"].items())
        print(f"{path}: {cells}")
    if args.json:
        from ..core.files import atomic_write_json

        atomic_write_json(args.json, {"scenario": scenario, "records": args.record, "rows": rows})
    return 0


def _run_time_budget(args: argparse.Namespace) -> int:
    from ..evaluation.time_budget import time_budget

    rec = _record(args.record, args.series)

    def on_row(r):
        if args.verbose:
            print(f"{r['seed']}  {r['outcome']:9s} {r['sim_time_s']:6.1f} s  stopped {r['stopped_s']:5.1f} s  "
                  f"crawl {r['crawl_s']:5.1f} s  moving {r['moving_speed'] or 0:4.1f} m/s  brake "
                  f"{100 * r['braking_share']:4.1f} %  AEB {100 * r['aeb_share']:4.1f} %")

    res = time_budget(rec, args.episodes, on_row)
    m = res["summary"]

    def f(x, fmt, scale=1.0):
        return "-" if x is None else fmt.format(scale * x)

    print(f"{rec['scenario']} {rec['policy']} ({rec.get('sensor', 'front')}): {m['succeeded']} of "
          f"{m['replayed']} replays succeeded; t50 {f(m['t50_s'], '{:.1f} s')}, mean "
          f"{f(m['sim_time_s'], '{:.1f} s')}: stopped {f(m['stopped_s'], '{:.1f} s')}, crawling (< 3 m/s) "
          f"{f(m['crawl_s'], '{:.1f} s')}, {f(m['moving_speed'], '{:.2f} m/s')} when moving; braking on "
          f"{f(m['braking_share'], '{:.1f} %', 100)} of frames, AEB on {f(m['aeb_share'], '{:.1f} %', 100)}; "
          f"the plan asks for {f(m['plan_end_speed'], '{:.2f} m/s')}")
    if args.json:
        from ..core.files import atomic_write_json

        atomic_write_json(args.json, {"record": _source(args), **res})
    return 0


def register(sub) -> None:
    p = sub.add_parser("collisions", help="replay and classify the collisions of an evaluation record",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--record", required=True, help="a results/eval-*.json written by stgat-hrl evaluate, or a "
                                                   "stress-sweep record with --series")
    p.add_argument("--series", default=None, metavar="POLICY@LEVEL",
                   help="with a stress-sweep record: its evaluation to replay, e.g. gat-hrl+response@0.3")
    p.add_argument("--json", help="write the classification here")
    p.set_defaults(func=_run)
    q = sub.add_parser("outcomes-by-entry", help="success rate of evaluation records by the ego's entry arm "
                                                  "(five-way: major road vs minor arms)")
    q.add_argument("--record", required=True, action="append", help="results/eval-*.json (repeatable, one scenario), "
                                                                     "or stress-sweep records with --series")
    q.add_argument("--series", default=None, metavar="POLICY@LEVEL",
                   help="with stress-sweep records: the evaluation of each to group")
    q.add_argument("--json", help="write the table here")
    q.set_defaults(func=_run_by_entry)
    t = sub.add_parser("time-budget", help="replay the successes of an evaluation record: time stopped, crawling "
                                           "and moving, braking and AEB shares, the plans' speed")
    t.add_argument("--record", required=True, help="a results/eval-*.json written by stgat-hrl evaluate, or a "
                                                   "stress-sweep record with --series")
    t.add_argument("--series", default=None, metavar="POLICY@LEVEL", help="with a stress-sweep record: its evaluation")
    t.add_argument("--episodes", type=int, help="the first N successes (default: all)")
    t.add_argument("--json", help="write the rows and the summary here")
    t.add_argument("--verbose", action="store_true", help="one line per episode")
    t.set_defaults(func=_run_time_budget)
