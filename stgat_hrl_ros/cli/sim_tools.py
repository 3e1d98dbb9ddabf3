"""`stgat-hrl traffic`, `stgat-hrl render` and `stgat-hrl bench sim`."""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from ..config import SCENARIOS
from ..core.files import atomic_write_json

SCENARIO_CHOICES = SCENARIOS


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("traffic", help="background traffic only: spawn / collision statistics")
    p.add_argument("--scenario", required=True, choices=SCENARIO_CHOICES)
    p.add_argument("--sim-seconds", type=float, default=1800.0, help="simulated time [s]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--vehicles", type=int, default=None, help="concurrent vehicles (default per scenario)")
    p.add_argument("--json", default=None, help="write the result here")
    from .stress_tools import add_traffic_arguments

    add_traffic_arguments(p)        # --stress / --levels / --seeds: collisions per 1,000 vehicles under a stress
    p.set_defaults(func=cmd_traffic)

    r = sub.add_parser("render", help="PNG frames + MP4 of one episode (built-in lane-keeping ego)")
    r.add_argument("--scenario", required=True, choices=SCENARIO_CHOICES)
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--out", required=True, help="output directory")
    r.add_argument("--vehicles", type=int, default=None)
    r.add_argument("--max-frames", type=int, default=600)
    r.add_argument("--view", choices=("map", "ego"), default="map")
    r.add_argument("--every", type=int, default=1, help="write every k-th frame as PNG")
    r.set_defaults(func=cmd_render)


def register_bench(bench_sub: argparse._SubParsersAction) -> None:
    b = bench_sub.add_parser("sim", help="env steps/s: ours vs the same map from stock highway-env classes")
    b.add_argument("--scenario", required=True, choices=SCENARIO_CHOICES)
    b.add_argument("--vehicles", type=int, default=None)
    b.add_argument("--steps", type=int, default=500)
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--json", default=None)
    b.set_defaults(func=cmd_bench)


def cmd_traffic(args) -> int:
    from tqdm import tqdm

    from ..sim.traffic_check import run_traffic

    if args.stress:
        from .stress_tools import cmd_traffic_stress

        return cmd_traffic_stress(args)
    with tqdm(total=args.sim_seconds, unit="sim-s", desc=f"traffic {args.scenario}") as bar:
        res = run_traffic(args.scenario, args.sim_seconds, args.seed, args.vehicles,
                          progress=lambda ds: bar.update(ds))
    print(json.dumps(res, indent=2, sort_keys=True))
    if args.json:
        atomic_write_json(args.json, res)
    return 0


def cmd_bench(args) -> int:
    from ..sim.bench import bench_sim

    res = bench_sim(args.scenario, args.vehicles, args.steps, args.seed)
    print(f"{args.scenario}: ours {res['ours_steps_per_s']:.1f} steps/s, stock "
          f"{res['stock_steps_per_s']:.1f} steps/s, ratio {res['ratio']:.2f} (vs stock plain Road without "
          f"regulation: {res['stock_plain_road_steps_per_s']:.1f} steps/s, ratio {res['ratio_vs_plain_road']:.2f})")
    if args.json:
        atomic_write_json(args.json, res)
    return 0


def cmd_render(args) -> int:
    import cv2
    from tqdm import tqdm

    from ..sim import make_env
    from ..sim.simple_driver import LaneKeepDriver

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    scaling = 3.2 if args.view == "map" else 5.0
    env = make_env(args.scenario, vehicles=args.vehicles, render_mode="rgb_array",
                   render_center=args.view, scaling=scaling, screen_width=800, screen_height=800)
    obs, info = env.reset(seed=args.seed)
    driver = LaneKeepDriver()
    driver.reset(info["route"], args.seed)
    fps = int(round(1.0 / env.dt))
    video_path = out / f"{args.scenario}_seed{args.seed}.mp4"
    writer = None
    outcome = None
    n = 0
    for n in tqdm(range(args.max_frames), desc=f"render {args.scenario}"):
        frame = env.render()
        if writer is None:
            h, w = frame.shape[:2]
            writer = cv2.VideoWriter(str(video_path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
        writer.write(frame[:, :, ::-1])
        if n % max(args.every, 1) == 0:
            cv2.imwrite(str(out / f"frame_{n:04d}.png"), frame[:, :, ::-1])
        obs, _, term, trunc, info = env.step(driver.act(obs))
        if term or trunc:
            outcome = info["outcome"]
            break
    if writer is not None:
        writer.release()
    summary = {"scenario": args.scenario, "seed": args.seed, "frames": n + 1, "outcome": outcome,
               "video": os.fspath(video_path)}
    atomic_write_json(out / "render.json", summary)
    print(json.dumps(summary, indent=2))
    return 0
