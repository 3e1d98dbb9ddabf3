"""`stgat-hrl bench` targets that check the learners (argparse and printing; the toy tasks, the
off-policy loop and the measurements are training/toys.py):

    stgat-hrl bench sac-pendulum --steps 20000 --seed 0 --json out.json   # SAC reaches >= -200
    stgat-hrl bench wcsac-toy --json out.json      # WCSAC (hinge, cvar) keeps cost <= limit, SAC does not
    stgat-hrl bench sac --json out.json            # gradient updates/s: ours vs stable-baselines3
"""
from __future__ import annotations

import argparse

from ..core.files import atomic_write_json


def bench_sac_pendulum(args: argparse.Namespace) -> int:
    from ..training.toys import sac_pendulum

    out = sac_pendulum(args.steps, seed=args.seed, learning_starts=args.learning_starts, eval_every=args.eval_every,
                       eval_episodes=args.eval_episodes, progress=not args.no_progress)
    print(f"sac-pendulum: {args.steps} steps seed {args.seed}: eval mean return {out['final_eval_return']:.1f} "
          f"± {out['final_eval_return_std']:.1f} over {args.eval_episodes} episodes (target >= -200) "
          f"in {out['wall_s']:.0f} s -> {'PASS' if out['passed'] else 'FAIL'}")
    if args.json:
        atomic_write_json(args.json, out)
    return 0 if out["passed"] else 1


def bench_wcsac_toy(args: argparse.Namespace) -> int:
    from ..training.toys import TOY_COST_LIM, wcsac_toy

    def on_run(r):
        print(f"{r['algo']:5s} seed {r['seed']}: eval cost {r['eval_cost']:.2f} (limit {TOY_COST_LIM}) "
              f"return {r['eval_return']:.1f}  [{r['wall_s']:.0f} s]", flush=True)

    out = wcsac_toy(args.algos.split(","), args.steps, args.seeds, eval_every=args.eval_every,
                    progress=not args.no_progress, on_run=on_run)
    for algo, s in out["summary"].items():
        print(f"{algo:5s}: cost {s['eval_cost_mean']:.2f} vs limit {TOY_COST_LIM}, "
              f"return {s['eval_return_mean']:.1f}, {s['runs_below_limit']}/{s['runs']} runs below the limit")
    if args.json:
        atomic_write_json(args.json, out)
    return 0


def bench_sac_speed(args: argparse.Namespace) -> int:
    """Gradient updates/s of our SAC vs SB3's SAC (training.toys.sac_speed)."""
    from ..training.toys import sac_speed

    try:
        out = sac_speed(args.updates, args.rounds, args.buffer)
    except ImportError:
        print("stable-baselines3 is not installed: pip install 'stgat_hrl_ros[bench]'")
        return 2
    print(f"SAC gradient updates/s (batch {out['batch_size']}, nets {out['hidden']}, obs {out['obs_dim']}, "
          f"act {out['act_dim']}, {out['torch_threads']} thread): ours {out['ours_updates_per_s']:.1f}  "
          f"SB3 {out['sb3_updates_per_s']:.1f}  ratio {out['ratio']:.2f} (target >= 1)")
    if args.json:
        atomic_write_json(args.json, out)
    return 0 if out["passed"] else 1


# ---- registration -------------------------------------------------------------------------------------
def register_bench(bench_sub) -> None:
    p = bench_sub.add_parser("sac-pendulum", help="SAC on Pendulum-v1: eval return after N env steps (>= -200)")
    p.add_argument("--steps", type=int, default=20_000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--learning-starts", type=int, default=5000, help="[env steps] random warm-up")
    p.add_argument("--eval-every", type=int, default=2000)
    p.add_argument("--eval-episodes", type=int, default=20)
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--json", default=None, help="write results to this JSON file")
    p.set_defaults(func=bench_sac_pendulum)

    p = bench_sub.add_parser("wcsac-toy", help="WCSAC (hinge, cvar) vs SAC on PointHazardEnv: episode cost vs limit")
    p.add_argument("--steps", type=int, default=10_000)
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--algos", default="sac,hinge,cvar")
    p.add_argument("--eval-every", type=int, default=0)
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--json", default=None)
    p.set_defaults(func=bench_wcsac_toy)

    p = bench_sub.add_parser("sac", help="gradient updates/s of our SAC vs stable-baselines3 SAC (ratio >= 1)")
    p.add_argument("--updates", type=int, default=200, help="updates per timed round")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--buffer", type=int, default=50_000)
    p.add_argument("--json", default=None)
    p.set_defaults(func=bench_sac_speed)
