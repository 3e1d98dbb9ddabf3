"""`stgat-hrl validate`: choose among trained weight sets on validation seeds (evaluation/validation.py).

    stgat-hrl validate --policy gat-hrl-mapless --episodes 100 --workers 2 \
        --candidate s0=runs/plan_mapless_s0/weights/hrl_planner_stgat_both.pt \
        --candidate s1=runs/plan_mapless_s1/weights/hrl_planner_stgat_both.pt \
        --json results/validation/gat-hrl-mapless.json
"""
from __future__ import annotations

import argparse

from ..config import HIERARCHICAL, SCENARIOS, SENSORS, VALIDATION_SEED_START


def register(sub) -> None:
    p = sub.add_parser("validate", help="select among trained weights on validation seeds (rates with standard errors)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", required=True, choices=HIERARCHICAL)
    p.add_argument("--candidate", action="append", required=True, metavar="NAME=PLANNER.pt[,CONTROLLER.pt]",
                   help="a weight set (repeatable; an empty file keeps the packaged one)")
    p.add_argument("--episodes", type=int, default=100, help="validation episodes per scenario (default 100)")
    p.add_argument("--seed-start", type=int, default=VALIDATION_SEED_START)
    p.add_argument("--scenario", action="append", choices=SCENARIOS, help="default: both")
    p.add_argument("--sensor", choices=SENSORS, default="front")
    p.add_argument("--vehicles", type=int, help="concurrent background vehicles (default: the scenario's density)")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--json", required=True, help="output path (written atomically)")
    p.add_argument("--resume", action="store_true",
                   help="keep the candidates already in --json (same protocol), evaluate the others")
    p.add_argument("--confirm", type=int, default=0, metavar="K",
                   help="a confirmation stage: the K leading candidates of the screen (and the one that keeps "
                        "every packaged file, whatever its rank) also drive "
                        "--confirm-episodes more validation seeds per scenario (after the screen's), and the "
                        "selection is made among them on all their episodes (default 0: the screen selects)")
    p.add_argument("--confirm-episodes", type=int, default=0, metavar="N",
                   help="episodes per scenario of the confirmation stage (with --confirm)")
    p.add_argument("--png", default=None, help="also plot each candidate's success with its standard error")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..core.files import atomic_write_json
    from ..evaluation.validation import format_rows, validate

    import json
    from pathlib import Path

    try:
        previous = json.loads(Path(args.json).read_text()) if args.resume and Path(args.json).is_file() else None
        rec = validate(args.policy, args.candidate, episodes=args.episodes, seed_start=args.seed_start,
                       scenarios=args.scenario or SCENARIOS, workers=args.workers, progress=not args.no_progress,
                       previous=previous, on_candidate=lambda r: atomic_write_json(args.json, r), sensor=args.sensor,
                       confirm=args.confirm, confirm_episodes=args.confirm_episodes,
                       **({} if args.vehicles is None else {"vehicles": args.vehicles}))
    except (ValueError, OSError, RuntimeError) as exc:
        raise SystemExit(f"stgat-hrl validate: {exc}")
    atomic_write_json(args.json, rec)
    print(format_rows(rec))
    print(f"selected: {rec['selected']}")
    if args.png:
        from ..evaluation.validation import plot_rows

        plot_rows(rec, args.png)
        print(f"wrote {args.png}")
    return 0
