"""Env steps/s of the project's scenario env vs. the stock-class build (same map, count, seeds)."""
from __future__ import annotations

import time
from typing import Optional

import numpy as np

from .env import DEFAULT_VEHICLES, make_env
from .stock import StockScenarioEnv


def _run(env, steps: int, seed: int, action) -> float:
    env.reset(seed=seed)
    k = 0
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(action)
        if term or trunc:
            k += 1
            env.reset(seed=seed + k)
    return steps / (time.perf_counter() - t0)


def bench_sim(scenario: str, vehicles: Optional[int] = None, steps: int = 300, seed: int = 0) -> dict:
    """Both envs hold the ego still (ours: full brake; stock: zero action from rest)."""
    k = DEFAULT_VEHICLES[scenario] if vehicles is None else int(vehicles)
    ours = make_env(scenario, vehicles=k)
    stock = StockScenarioEnv(scenario, vehicles=k)
    _run(ours, 20, seed, np.array([0.0, 0.0, 1.0, 0.0]))          # warm-up (caches, imports)
    _run(stock, 5, seed, np.array([0.0, 0.0]))
    ours_sps = _run(ours, steps, seed, np.array([0.0, 0.0, 1.0, 0.0]))
    stock_sps = _run(stock, max(steps // 5, 20), seed, np.array([0.0, 0.0]))
    plain = StockScenarioEnv(scenario, vehicles=k, regulated=False)
    _run(plain, 5, seed, np.array([0.0, 0.0]))
    plain_sps = _run(plain, max(steps // 5, 20), seed, np.array([0.0, 0.0]))
    return {"scenario": scenario, "vehicles": k, "steps": steps, "seed": seed,
            "ours_steps_per_s": ours_sps, "stock_steps_per_s": stock_sps,
            "ratio": ours_sps / stock_sps, "dt_s": 0.1,
            "stock_plain_road_steps_per_s": plain_sps, "ratio_vs_plain_road": ours_sps / plain_sps,
            "note": "same map, vehicle count and seeds in one process; stock = RegulatedRoad + "
                    "IDMVehicle + Kinematics observation + ContinuousAction ego; ratio_vs_plain_road: the same "
                    "with a plain Road (no regulation, i.e. no yielding at all)"}
