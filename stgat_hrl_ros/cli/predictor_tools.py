"""`stgat-hrl collect | train-predictor | predict-eval` and `stgat-hrl bench predictor`.

collect          run seeded sim episodes (traffic + a baseline ego driver), write one npz per
                 episode under DIR/{train,val,test}/ (format: core/prediction/dataset.py)
train-predictor  train the ST-GAT on DIR/train (early stopping on DIR/val), write weights
                 (.pt), manifest (.json: sha256, config, data seeds, metrics), loss log (.csv),
                 loss curve (.png) and a resumable checkpoint (.ckpt)
predict-eval     ADE / FDE at 1, 2, 3 s for stgat, cv and ctrv on freshly simulated seeds that the
                 model never saw, plus the ST-GAT inference time per frame
bench predictor  ST-GAT ms/frame for 8/16/32/64 agents on one CPU thread, vs the cv baseline

Argument parsing and printing only: training in training/stgat.py, recording in
training/recording.py, metrics and timing in evaluation/prediction_metrics.py.
"""
from __future__ import annotations

import json
import os

from ..config import POLICIES, SCENARIOS, SENSORS
from ..evaluation.prediction_metrics import DEFAULT_EVAL_SEED_START
from ..sim.signals import INTENTS


# ------------------------------------------------------------------------------------------------
def cmd_collect(args) -> int:
    from ..training.recording import collect_episodes

    n_frames = collect_episodes(args.out, args.scenario, args.episodes, args.seed_start, policy=args.policy,
                                max_steps=args.max_steps, overwrite=args.overwrite, intent=args.intent,
                                signal=_signal_kwargs(args))
    print(f"collect: {args.episodes} episodes of {args.scenario} ({n_frames} new frames) -> {args.out}")
    return 0


def cmd_train(args) -> int:
    from ..core.prediction import dataset as pdata
    from ..core.prediction.stgat import STGATConfig
    from ..evaluation.prediction_metrics import threads
    from ..training.stgat import dataset_info, train_predictor

    threads(1)
    kw = dict(stride=args.stride, max_nodes=args.max_nodes, radius=args.radius)
    try:
        train = pdata.load_split(args.data, "train", **kw)
        val = pdata.load_split(args.data, "val", **{**kw, "stride": max(args.stride, 2)})
    except (OSError, ValueError) as e:      # no such directory, no episodes of a split in it
        raise SystemExit(f"train-predictor --data {args.data}: {e}")
    print(f"train samples {len(train['feats'])}, val samples {len(val['feats'])}")
    cfg = STGATConfig(d_model=args.d_model, heads=args.heads, latent_dim=args.latent_dim, dec_chunk=args.dec_chunk)
    m = train_predictor(train, val, args.out, cfg=cfg, epochs=args.epochs, max_minutes=args.max_minutes,
                        batch=args.batch, lr=args.lr, patience=args.patience, seed=args.seed,
                        data_info=dataset_info(args.data), resume=not args.no_resume,
                        steps_per_epoch=args.steps_per_epoch, init=args.init)
    print(json.dumps(m["metrics"], indent=2))
    return 0


def cmd_predict_eval(args) -> int:
    from ..core.files import atomic_write_json
    from ..core.weights import WeightsError
    from ..evaluation.prediction_metrics import SeenSeedsError, predict_eval, threads

    threads(1)
    try:
        res = predict_eval(args.scenario, args.episodes, args.seed_start, weights=args.weights, policy=args.policy,
                           stride=args.stride, max_nodes=args.max_nodes, radius=args.radius,
                           data_cache=args.data_cache, allow_seen=args.allow_seen, sensor=args.sensor,
                           intent=args.intent, signal=_signal_kwargs(args))
    except (SeenSeedsError, WeightsError) as e:       # seeds the weights were trained on; a bad --weights file
        raise SystemExit(f"predict-eval: {e}")
    atomic_write_json(args.json, res)
    print(f"{'':6s} " + " ".join(f"{k:>8s}" for k in res["cv"]))
    for name in ("stgat", "cv", "ctrv"):
        print(f"{name:6s} " + " ".join(f"{v:8.3f}" for v in res[name].values()))
    print(f"ST-GAT vs cv at 3 s: ADE -{100 * res['vs_cv_ade_3s']:.1f} %, FDE -{100 * res['vs_cv_fde_3s']:.1f} %; "
          f"inference {res['inference']['mean_ms']:.3f} ms/frame ({res['inference']['mean_agents']:.1f} agents)")
    return 0


def cmd_bench(args) -> int:
    from ..evaluation.prediction_metrics import bench_predictor

    from ..core.types import T_F, T_H

    res = bench_predictor(tuple(args.agents), args.reps, args.weights)
    print(f"ST-GAT inference per frame (prepare + net + map-frame output), one CPU thread, T_h = {T_H}, "
          f"T_f = {T_F}, median of {args.reps} frames; reference = eager torch with a {T_F}-step GRU decoder, "
          f"timed interleaved; load average {os.getloadavg()[0]:.1f}")
    print("(on a shared, loaded machine the median includes preemption; min is the uncontended cost)")
    print(f"{'agents':>6s} {'stgat ms':>9s} {'min ms':>7s} {'cpu ms':>7s} {'ref ms':>7s} {'ref min':>7s} "
          f"{'ref/stgat (min)':>15s} {'cv ms':>7s}")
    for N, r in res.items():
        print(f"{N:6d} {r['stgat_ms']:9.3f} {r['stgat_min_ms']:7.3f} {r['stgat_cpu_ms']:7.3f} "
              f"{r['reference_ms']:7.3f} {r['reference_min_ms']:7.3f} "
              f"{r['reference_min_ms'] / r['stgat_min_ms']:15.2f} {r['cv_ms']:7.3f}")
    if args.json:
        from ..core.files import atomic_write_json

        atomic_write_json(args.json, {str(k): v for k, v in res.items()})
    return 0


# ------------------------------------------------------------------------------------------------
def _signal_kwargs(args) -> dict:
    """make_env's signal parameters that were given on the command line."""
    return {k: getattr(args, k) for k in ("signal_distance_m", "never_signal_share", "wrong_signal_share")
            if getattr(args, k) is not None}


def _add_intent_args(p) -> None:
    p.add_argument("--intent", default="signal", choices=INTENTS,
                   help="what the other vehicles' turn_signal (eq. 1's p) carries: signal = the indicator "
                        "they show (sim/signals.py, default), oracle = their route's turn, none = 0")
    p.add_argument("--signal-distance-m", type=float, default=None,
                   help="[m] indicator on this far before the junction entry (default 30)")
    p.add_argument("--never-signal-share", type=float, default=None,
                   help="share of vehicles that never signal (default 0)")
    p.add_argument("--wrong-signal-share", type=float, default=None,
                   help="share of vehicles that signal the wrong way (default 0)")


def register(sub) -> None:
    p = sub.add_parser("collect", help="record sim episodes for trajectory prediction (npz)")
    p.add_argument("--scenario", required=True, choices=SCENARIOS + ("synthetic",))
    p.add_argument("--episodes", type=int, required=True)
    p.add_argument("--seed-start", type=int, default=0)
    p.add_argument("--out", required=True)
    p.add_argument("--policy", default="idm", choices=POLICIES, help="the ego's driver")
    p.add_argument("--max-steps", type=int, default=None)
    p.add_argument("--overwrite", action="store_true")
    _add_intent_args(p)
    p.set_defaults(func=cmd_collect)

    p = sub.add_parser("train-predictor", help="train the ST-GAT on collected episodes")
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True, help="weights path (.pt); .json/.csv/.png/.ckpt beside it")
    p.add_argument("--epochs", type=int, default=30)
    p.add_argument("--max-minutes", type=float, default=60.0)
    p.add_argument("--batch", type=int, default=64)
    p.add_argument("--lr", type=float, default=2e-3)
    p.add_argument("--patience", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--stride", type=int, default=1, help="frames between training samples")
    p.add_argument("--max-nodes", type=int, default=16)
    p.add_argument("--radius", type=float, default=50.0)
    p.add_argument("--steps-per-epoch", type=int, default=None)
    p.add_argument("--d-model", type=int, default=32)
    p.add_argument("--heads", type=int, default=2)
    p.add_argument("--latent-dim", type=int, default=32)
    p.add_argument("--dec-chunk", type=int, default=10)
    p.add_argument("--no-resume", action="store_true")
    p.add_argument("--init", default=None, help="start from these weights (fine-tuning)")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("predict-eval", help="ADE/FDE of stgat, cv, ctrv on held-out seeds")
    p.add_argument("--scenario", required=True, choices=SCENARIOS + ("synthetic",))
    p.add_argument("--episodes", type=int, required=True)
    p.add_argument("--seed-start", type=int, default=DEFAULT_EVAL_SEED_START)
    p.add_argument("--json", required=True)
    p.add_argument("--weights", default=None)
    p.add_argument("--policy", default="idm", choices=POLICIES, help="the ego's driver")
    p.add_argument("--stride", type=int, default=2)
    p.add_argument("--max-nodes", type=int, default=16)
    p.add_argument("--radius", type=float, default=50.0)
    p.add_argument("--data-cache", default=None, help="dir to cache/reuse the simulated episodes")
    p.add_argument("--allow-seen", action="store_true")
    p.add_argument("--sensor", default="none", choices=("none",) + SENSORS,
                   help="none: ground-truth graph of all vehicles within --radius (default); "
                        "front/surround: the graph a core/perception/sensor.py rig would see (history masked too)")
    _add_intent_args(p)
    p.set_defaults(func=cmd_predict_eval)


def register_bench(bench_sub) -> None:
    p = bench_sub.add_parser("predictor", help="ST-GAT ms/frame for 8/16/32/64 agents (one thread)")
    p.add_argument("--agents", type=int, nargs="+", default=[8, 16, 32, 64])
    p.add_argument("--reps", type=int, default=300)
    p.add_argument("--weights", default=None)
    p.add_argument("--json", default=None)
    p.set_defaults(func=cmd_bench)
