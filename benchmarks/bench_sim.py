"""Env steps/s of the project's scenarios vs. the same maps from stock highway-env classes.

    OMP_NUM_THREADS=1 python benchmarks/bench_sim.py [--steps 500] [--json out.json]

Same as `stgat-hrl bench sim --scenario NAME`, for both scenarios in one process.
"""
from __future__ import annotations

import argparse

from stgat_hrl_ros.core.files import atomic_write_json
from stgat_hrl_ros.sim import SCENARIOS
from stgat_hrl_ros.sim.bench import bench_sim


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--vehicles", type=int, default=None)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    out = {}
    for sc in SCENARIOS:
        res = bench_sim(sc, args.vehicles, args.steps)
        out[sc] = res
        print(f"{sc}: ours {res['ours_steps_per_s']:.1f} steps/s, stock {res['stock_steps_per_s']:.1f} "
              f"steps/s, ratio {res['ratio']:.1f}")
    if args.json:
        atomic_write_json(args.json, out)


if __name__ == "__main__":
    main()
