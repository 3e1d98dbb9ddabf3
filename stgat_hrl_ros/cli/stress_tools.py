"""`stgat-hrl stress-sweep` (a stress over its levels, every policy on one plot) and the stressed
form of `stgat-hrl traffic` (background-traffic collisions per 1,000 vehicles under a stress).
Argument parsing and printing only; the logic is evaluation/stress.py."""
from __future__ import annotations

import argparse
import json
import os

from ..config import SCENARIOS, TEST_SEED_START
from ..core.files import atomic_write_json, check_writable


def register(sub: argparse._SubParsersAction) -> None:
    from ..evaluation.stress import STRESSES, sweep_series

    p = sub.add_parser("stress-sweep", help="success / collision / timeout rate of policies against the level "
                                            "of one stress (the same seeds at every level)")
    p.add_argument("--scenario", required=True, choices=SCENARIOS)
    p.add_argument("--policy", action="append", required=True, choices=sweep_series(),
                   help="repeatable; <policy>+response: a hierarchical policy with the risk-constrained response")
    p.add_argument("--stress", required=True, choices=STRESSES)
    p.add_argument("--levels", required=True, type=_levels, help="comma-separated, e.g. 0,0.05,0.15")
    p.add_argument("--episodes", type=int, default=30)
    p.add_argument("--seed-start", type=int, default=TEST_SEED_START)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--time-limit-s", type=float, default=None, help="[s] episode limit (default: the scenario's)")
    p.add_argument("--baseline", default=None, help="another sweep record (same scenario, episodes, seeds and "
                                                    "time limit) whose level-0 runs are reused (level 0 = no "
                                                    "stress exactly)")
    p.add_argument("--json", required=True, help="the sweep record (written atomically, after each evaluation "
                                                 "too, with complete: false until the last)")
    p.add_argument("--resume", action="store_true", help="keep the evaluations an existing --json record of this "
                                                         "sweep holds and run only the others")
    p.add_argument("--png", default=None, help="the plot (written atomically)")
    p.set_defaults(func=cmd_sweep)


def add_traffic_arguments(p: argparse.ArgumentParser) -> None:
    """The stress options of `stgat-hrl traffic` (cli/sim_tools.py)."""
    p.add_argument("--stress", action="append", metavar="NAME[=LEVEL]",
                   help="traffic stress (repeatable: combined; evaluation/stress.py); with --levels a bare NAME "
                        "and a row per level")
    p.add_argument("--levels", type=_levels, default=None, help="with one --stress NAME: comma-separated levels")
    p.add_argument("--seeds", type=int, default=1, help="with --stress: seeds --seed, --seed + 1, ... (each "
                                                        "--sim-seconds long), summed")


def _levels(text: str):
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"levels must be comma-separated numbers, got {text!r}") from None


def cmd_sweep(args: argparse.Namespace) -> int:
    from ..evaluation.runner import EvaluationInputError
    from ..evaluation.stress import format_sweep, plot_sweep, sweep

    if args.episodes < 1:
        raise SystemExit("--episodes must be >= 1")
    for flag, path in (("--json", args.json), ("--png", args.png)):
        try:
            if path:
                check_writable(path)
        except ValueError as e:
            raise SystemExit(f"{flag}: {e}")
    try:
        baseline = _load(args.baseline) if args.baseline else None
        resume = _load(args.json) if args.resume and os.path.exists(args.json) else None
    except (OSError, ValueError) as e:
        raise SystemExit(f"stgat-hrl stress-sweep: {e}")
    try:
        rec = sweep(args.scenario, args.policy, args.stress, args.levels, args.episodes, args.seed_start,
                    workers=args.workers, baseline=baseline, resume=resume,
                    on_record=lambda partial: atomic_write_json(args.json, partial), time_limit_s=args.time_limit_s)
    except EvaluationInputError as e:    # found before the first episode; a failure inside one is a bug
        raise SystemExit(f"stgat-hrl stress-sweep: {e}")
    atomic_write_json(args.json, rec)
    print(format_sweep([rec]))
    print(f"wrote {args.json}")
    if args.png:
        plot_sweep(rec, args.png)
        print(f"wrote {args.png}")
    return 0


def _load(path: str) -> dict:
    try:
        with open(path) as fh:
            return json.load(fh)
    except json.JSONDecodeError as e:
        raise ValueError(f"{path} is not a JSON record: {e}") from None


def cmd_traffic_stress(args: argparse.Namespace) -> int:
    """`stgat-hrl traffic --stress ...`: a row per level (or one for the combination), summed over seeds."""
    from ..evaluation.stress import format_traffic_check, parse_stress, traffic_check

    if args.seeds < 1:
        raise SystemExit("--seeds must be >= 1")
    try:
        if args.levels is not None:
            if len(args.stress) != 1 or "=" in args.stress[0]:
                raise ValueError("--levels takes exactly one bare --stress NAME")
            name = args.stress[0].strip()
            parse_stress([name])
            rows = [{name: x} for x in args.levels]
        else:
            rows = [parse_stress(args.stress)]
        rec = traffic_check(args.scenario, rows, range(args.seed, args.seed + args.seeds), args.sim_seconds,
                            args.vehicles)
    except ValueError as e:
        raise SystemExit(f"stgat-hrl traffic: {e}")
    print(format_traffic_check(rec))
    if args.json:
        atomic_write_json(args.json, rec)
        print(f"wrote {args.json}")
    return 0
