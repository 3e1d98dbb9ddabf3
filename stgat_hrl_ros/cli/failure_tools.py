"""`stgat-hrl collisions` and `stgat-hrl outcomes-by-entry` (argparse and printing; the replay and
the classification are evaluation/failures.py):

    stgat-hrl collisions --record results/eval-fiveway-gat-hrl.json [--json out.json]
    stgat-hrl outcomes-by-entry --record results/eval-fiveway-gat-hrl.json [--record ...] [--json out.json]
"""
from __future__ import annotations

import argparse
import json


def _run(args: argparse.Namespace) -> int:
    from ..evaluation.failures import classify_collisions

    rec = json.load(open(args.record))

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

        atomic_write_json(args.json, {"record": args.record, **res})
    return 0


def _run_by_entry(args: argparse.Namespace) -> int:
    recs = [json.load(open(r)) for r in args.record]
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


def register(sub) -> None:
    p = sub.add_parser("collisions", help="replay and classify the collisions of an evaluation record",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--record", required=True, help="a results/eval-*.json written by stgat-hrl evaluate")
    p.add_argument("--json", help="write the classification here")
    p.set_defaults(func=_run)
    q = sub.add_parser("outcomes-by-entry", help="success rate of evaluation records by the ego's entry arm "
                                                  "(five-way: major road vs minor arms)")
    q.add_argument("--record", required=True, action="append", help="results/eval-*.json (repeatable, one scenario)")
    q.add_argument("--json", help="write the table here")
    q.set_defaults(func=_run_by_entry)
