"""`stgat-hrl train`: train one level of the hierarchy (or the flat ablation) in-process.

    stgat-hrl train --stage controller --scenario both --steps 20000 --out runs/ctrl --context stgat --prediction stgat [--resume] [--config smoke]
    stgat-hrl train --stage planner --scenario both --steps 4000 --out runs/plan \
        --controller-weights runs/ctrl/weights/hrl_controller_stgat_both.pt --context stgat --prediction stgat
    stgat-hrl train --stage flat --scenario both --steps 20000 --out runs/flat

`--steps` counts RL env steps after the demonstration phase (controller/flat: frames; planner:
planner decisions of 5 frames). Outputs: see stgat_hrl_ros/training/loop.py.
"""
from __future__ import annotations

import argparse
import json
from typing import Optional

from ..config import SCENARIOS, VALIDATION_SEED_START
from ..core.prediction.context import CONTEXTS
from ..core.prediction.stage import PredictionStage


def command_line(args: argparse.Namespace) -> Optional[str]:
    """`stgat-hrl ARGS...` as the command line gave them (cli.main keeps them as args.argv), or None."""
    import shlex

    argv = getattr(args, "argv", None)
    return None if argv is None else "stgat-hrl " + shlex.join(argv)


def _run(args: argparse.Namespace) -> int:
    import os

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from stgat_hrl_ros.training.loop import train

    over = {}
    if args.context:
        over["context"] = args.context
    if args.prediction:
        over["prediction"] = args.prediction
    if args.stgat_weights:
        over["stgat_weights"] = args.stgat_weights
    if args.seed is not None:
        over["seed"] = args.seed
    if args.state:
        over["state"] = args.state
    try:
        man = train(args.stage, args.scenario, args.steps, args.out, resume=args.resume, config=args.config,
                    overrides=over, controller_weights=args.controller_weights, progress=not args.no_progress,
                    max_wall_s=args.max_wall_s, workers=args.workers, ray_address=args.ray_address,
                    command=command_line(args))
    except ValueError as exc:
        raise SystemExit(f"stgat-hrl train: {exc}")
    best = man.get("metrics") or {}
    print(json.dumps({"weights": man["file"], "sha256": man["sha256"], "complete": man.get("complete"),
                      "env_steps": man.get("total_env_steps"), "wall_s": man.get("total_wall_s"),
                      "val_success_rate": best.get("success_rate"),
                      "expert_val_success_rate": (man.get("expert_val") or {}).get("success_rate")}, indent=2))
    return 0


def register(sub) -> None:
    from stgat_hrl_ros.core.control.wcsac_controller import CONTROLLER_STATES
    from stgat_hrl_ros.core.planning.sac_planner import PLANNER_STATES

    p = sub.add_parser("train", help="train the SAC planner / WCSAC controller / flat-sac ablation",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--stage", required=True, choices=("controller", "planner", "flat"))
    p.add_argument("--scenario", required=True, choices=SCENARIOS + ("both",))
    p.add_argument("--steps", type=int, required=True, help="RL env steps after the demonstration phase")
    p.add_argument("--out", required=True, help="run directory (logs, checkpoints, weights)")
    p.add_argument("--resume", action="store_true", help="continue from OUT/ckpt after a kill")
    p.add_argument("--config", default="default", help="a recipe of params/hrl_training.yaml: smoke, default or any name under `configs`")
    p.add_argument("--context", choices=CONTEXTS, help="c_t of eq. 7 (config default: none)")
    p.add_argument("--prediction", choices=PredictionStage.KINDS, help="predictor for risk + c_t")
    p.add_argument("--controller-weights", help="planner stage: the frozen controller (default: Stanley)")
    p.add_argument("--stgat-weights", help="ST-GAT .pt (with its .json) for prediction/c_t (default: committed)")
    p.add_argument("--seed", type=int)
    p.add_argument("--state", choices=sorted(set(PLANNER_STATES) | set(CONTROLLER_STATES)),
                   help="learned state fields (config default: map; norisk, nodist: controller only)")
    p.add_argument("--max-wall-s", type=float, help="stop (checkpointed, resumable) after this wall time")
    p.add_argument("--workers", type=int, default=0,
                   help="rollout workers on Ray (training/rollouts.py; 0 = the learner steps one environment itself)")
    p.add_argument("--ray-address", help="an existing Ray cluster (default: a local one of --workers cores)")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=_run)
    register_critic(sub)


def _run_critic_check(args: argparse.Namespace) -> int:
    import os

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from stgat_hrl_ros.core.files import atomic_write_json
    from stgat_hrl_ros.core.weights import WeightsError
    from stgat_hrl_ros.training.safety_critic import critic_check

    try:
        rec = critic_check(args.weights, episodes=args.episodes, seed_start=args.seed_start,
                           scenarios=args.scenario or ("roundabout", "fiveway"), run_dir=args.run)
    except (WeightsError, OSError, ValueError, KeyError) as exc:
        raise SystemExit(f"stgat-hrl safety-critic: {exc}")
    atomic_write_json(args.json, rec)
    th = rec["training_hinge"] or {}
    print(f"{rec['frames']} frames, outcomes {rec['outcomes']}: predicted {rec['mean_pred']:.3f} vs realised "
          f"{rec['mean_real']:.3f} (corr {rec['corr']}), hinge active {100 * rec['hinge_active_eval']:.1f} % "
          f"at evaluation, realised > d {100 * rec['realised_above_d']:.1f} %; in training "
          f"{th.get('mean', float('nan')) * 100:.1f} % (last quarter {th.get('last_quarter_mean', float('nan')) * 100:.1f} %)")
    return 0


def register_critic(sub) -> None:
    from stgat_hrl_ros.training import safety_critic

    p = sub.add_parser("safety-critic", help="a WCSAC controller's safety critic: predicted vs realised cost, "
                       "hinge activity", description=safety_critic.__doc__)
    p.add_argument("--weights", required=True, help="controller .pt written with its critics (stgat-hrl train)")
    p.add_argument("--episodes", type=int, default=20, help="validation episodes per scenario")
    p.add_argument("--seed-start", type=int, default=VALIDATION_SEED_START)
    p.add_argument("--scenario", action="append", choices=SCENARIOS)
    p.add_argument("--run", help="the training run directory: its updates.csv gives the hinge activity in training")
    p.add_argument("--json", required=True)
    p.set_defaults(func=_run_critic_check)


def _run_bench(args: argparse.Namespace) -> int:
    import os

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from stgat_hrl_ros.core.files import atomic_write_json
    from stgat_hrl_ros.training.rollouts import bench_train

    try:
        workers = [int(w) for w in args.workers.split(",") if w.strip()]
    except ValueError:
        raise SystemExit(f"--workers: a comma list of worker counts, got {args.workers!r}")
    if 0 not in workers:
        workers = [0] + workers          # the local loop is the baseline of the ratios
    rec = bench_train(workers, steps=args.steps, ray_address=args.ray_address)
    atomic_write_json(args.json, rec)
    print(f"{'workers':>8}{'frames/s':>10}{'updates/s':>11}{'learner idle':>14}{'ratio':>7}")
    for r in rec["rows"]:
        idle = r.get("learner_idle_share")
        print(f"{r['workers']:>8}{r['frames_per_s']:>10.1f}{r['updates_per_s']:>11.1f}"
              f"{'-' if idle is None else f'{100 * idle:.0f} %':>14}{r['frames_ratio_to_local']:>7.2f}")
    return 0


def register_bench(bench_sub) -> None:
    p = bench_sub.add_parser("train", help="training throughput against the rollout worker count (Ray)")
    p.add_argument("--workers", default="1,2", help="comma list of worker counts (0, the local loop, is always run)")
    p.add_argument("--steps", type=int, default=2000, help="RL frames per run")
    p.add_argument("--ray-address")
    p.add_argument("--json", required=True)
    p.set_defaults(func=_run_bench)
