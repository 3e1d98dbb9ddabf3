"""`stgat-hrl risk-eval`: the collision-risk module measured as a detector (argparse and printing;
the protocol and the metrics are evaluation/risk_metrics.py); `stgat-hrl anomaly-calibrate`: the
anomaly guard's residual score (evaluation/anomaly_calibration.py)."""
from __future__ import annotations

import argparse

from ..config import SCENARIOS, SENSORS
from ..core.risk import RiskParams
from ..evaluation import anomaly_calibration
from ..evaluation.risk_metrics import DEFAULT_MARGIN_M, DEFAULT_THRESHOLD, PREDICTORS


# ----------------------------------------------------------------------------- CLI
def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("risk-eval", help="precision/recall of the collision-risk module as a detector")
    p.add_argument("--scenario", required=True, choices=SCENARIOS)
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--seed-start", type=int, default=200_000)
    p.add_argument("--policy", default="idm", help="ego driver from the policy registry (default idm)")
    p.add_argument("--vehicles", type=int, default=None)
    p.add_argument("--sensor", choices=SENSORS, default="front",
                   help="sensor rig for the cv/ctrv/stgat rows (oracle sees every vehicle)")
    p.add_argument("--predictors", default="cv,ctrv,oracle", help=f"comma list from {','.join(PREDICTORS)}")
    p.add_argument("--threshold", type=float, default=DEFAULT_THRESHOLD, help="risk threshold of the detector")
    p.add_argument("--window-s", type=float, default=2.0, help="[s] 'within the next W seconds'")
    p.add_argument("--near-miss-m", type=float, default=1.0, help="[m] box distance counted as a near miss")
    p.add_argument("--time-decay-s", type=float, default=RiskParams().time_decay_s, help="[s] risk time discount tau")
    p.add_argument("--margins", default=f"{DEFAULT_MARGIN_M:g}", help="[m] comma list of ego-box safety margins, one row each")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--json", required=True, help="output path (written atomically)")
    p.add_argument("--png", default=None, help="optional precision-recall curve PNG")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=run)

    c = sub.add_parser("anomaly-calibrate", help="the anomaly guard's residual score in plain and stressed traffic",
                       description=anomaly_calibration.__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    c.add_argument("--scenario", required=True, choices=SCENARIOS)
    c.add_argument("--episodes", type=int, default=20)
    c.add_argument("--seed-start", type=int, default=1000, help="default: training seeds (the guard is calibrated "
                                                                 "there, its threshold checked on validation seeds)")
    c.add_argument("--policy", default="gat-hrl")
    c.add_argument("--sensor", choices=SENSORS, default="front")
    c.add_argument("--stress", action="append", default=[], metavar="NAME=LEVEL",
                   help="a stressed condition (repeatable; each is a row beside plain traffic)")
    c.add_argument("--workers", type=int, default=1)
    c.add_argument("--json", required=True, help="output path (written atomically)")
    c.add_argument("--no-progress", action="store_true")
    c.set_defaults(func=run_calibrate)


def run_calibrate(args: argparse.Namespace) -> int:
    from ..core.files import atomic_write_json
    from ..evaluation.anomaly_calibration import calibrate, format_rows
    from ..evaluation.stress import parse_stress

    try:
        conds = [None] + [parse_stress([s]) for s in args.stress]
        rec = calibrate(args.scenario, args.episodes, args.seed_start, conds, policy=args.policy, sensor=args.sensor,
                        workers=args.workers, progress=not args.no_progress)
    except ValueError as e:
        raise SystemExit(f"stgat-hrl anomaly-calibrate: {e}")
    atomic_write_json(args.json, rec)
    print(format_rows(rec))
    return 0


def run(args: argparse.Namespace) -> int:
    from ..core.files import atomic_write_json
    from ..evaluation.risk_metrics import finite_or_none, format_table, plot_pr, risk_eval

    preds = [s.strip() for s in args.predictors.split(",") if s.strip()]
    try:
        params = RiskParams(time_decay_s=args.time_decay_s)
        margins = [float(m) for m in args.margins.split(",") if m.strip()]
        rec = risk_eval(args.scenario, args.episodes, args.seed_start, policy=args.policy, vehicles=args.vehicles,
                        sensor=args.sensor, predictors=preds, threshold=args.threshold, window_s=args.window_s,
                        near_miss_m=args.near_miss_m, params=params, margins=margins, workers=args.workers,
                        progress=not args.no_progress)
    except ValueError as exc:
        raise SystemExit(f"risk-eval: {exc}")
    atomic_write_json(args.json, finite_or_none(rec))
    if args.png:
        plot_pr(rec, args.png)
    print(format_table(rec))
    return 0
