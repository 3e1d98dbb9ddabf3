"""How the anomaly guard's residual score z (core.anomaly) is distributed, in plain traffic and
under the traffic stresses (behind `stgat-hrl anomaly-calibrate`).

Episodes of a learned stack with the guard watching but never acting (threshold = inf: the
episodes are the plain stack's); every frame, every vehicle whose prediction of `horizon_frames`
ago falls due gives a (residual, speed) sample. Per condition: the percentiles of z under the
guard's settings, the share of samples and of episodes above its threshold, and the residuals per
speed band (the raw material of sigma0_m / sigma_speed_s). A threshold is sound where plain
traffic stays below it and the stresses do not.
"""
from __future__ import annotations

import contextlib
import dataclasses
import functools
from typing import Dict, List, Optional, Sequence

import numpy as np

from ..core.anomaly import AnomalyGuard, AnomalyParams
from ..scaleout import local_pool, one_thread
from .runner import EpisodeSpec, build_driver, build_env, drive_episode

SPEED_BANDS = ((0.0, 1.0), (1.0, 4.0), (4.0, 8.0), (8.0, 40.0))    # [m/s]


def episode_residuals(spec: EpisodeSpec, params: AnomalyParams = AnomalyParams()) -> Dict:
    """One episode of `spec` (a hierarchical policy) with a watching guard: its (residual, speed) samples."""
    one_thread()
    env = build_env(spec)
    drv = build_driver(spec)
    if getattr(drv, "risk", None) is None:
        raise ValueError(f"policy {spec.policy!r} has no risk stage for the anomaly guard")
    drv.risk.guard = guard = AnomalyGuard(dataclasses.replace(params, threshold=float("inf")))
    samples: List[tuple] = []
    out = drive_episode(env, drv, spec.seed, on_obs=lambda obs, info: samples.extend(guard.residuals.values()))
    env.close()
    return {"seed": spec.seed, "outcome": out["outcome"], "sim_time_s": out["sim_time_s"],
            "samples": np.asarray(samples, np.float64).reshape(-1, 2)}


def summarise(episodes: List[Dict], params: AnomalyParams) -> Dict:
    a = np.concatenate([e["samples"] for e in episodes]) if episodes else np.zeros((0, 2))
    err, speed = a[:, 0], a[:, 1]
    z = err / (params.sigma0_m + params.sigma_speed_s * speed)
    ends = np.cumsum([len(e["samples"]) for e in episodes])[:-1]
    above = [bool(np.any(ze > params.threshold)) for ze in np.split(z, ends)] if episodes else []
    pct = (50.0, 99.0, 99.9)
    bands = {}
    for lo, hi in SPEED_BANDS:
        m = (speed >= lo) & (speed < hi)
        bands[f"{lo:g}-{hi:g}"] = ({"samples": int(m.sum()), **{f"residual_p{p:g}_m": float(np.percentile(err[m], p))
                                                             for p in pct}} if m.any() else {"samples": 0})
    return {"episodes": len(episodes), "samples": int(len(z)),
            "outcomes": {o: sum(e["outcome"] == o for e in episodes) for o in sorted({e["outcome"] for e in episodes})},
            **({f"z_p{p:g}": float(np.percentile(z, p)) for p in pct} if len(z) else {}),
            "z_max": float(z.max()) if len(z) else None,
            "share_above_threshold": float((z > params.threshold).mean()) if len(z) else 0.0,
            "episodes_above_threshold": int(sum(above)), "speed_bands": bands}


def calibrate(scenario: str, episodes: int, seed_start: int, stresses: Sequence[Optional[Dict[str, float]]],
              policy: str = "gat-hrl", sensor: str = "front", params: AnomalyParams = AnomalyParams(),
              workers: int = 1, progress: bool = True) -> Dict:
    """One row per condition (None = plain traffic, else {stress: level}) on the same seeds."""
    from tqdm import tqdm

    from .stress import check_stress, stress_name

    rows = []
    for st in stresses:
        levels = check_stress(st or {})
        specs = [EpisodeSpec(scenario, policy, seed_start + i, sensor=sensor, stress=tuple(levels.items()))
                 for i in range(episodes)]
        name = stress_name(levels)
        bar = tqdm(total=len(specs), desc=f"{policy}@{scenario} {name}", disable=not progress, unit="ep")
        eps = []
        run = functools.partial(episode_residuals, params=params)
        with (local_pool(workers) if workers > 1 else contextlib.nullcontext()) as pool:
            for r in (pool.map(run, specs) if pool is not None else map(run, specs)):
                eps.append(r)
                bar.update(1)
        bar.close()
        rows.append({"stress": levels, **summarise(eps, params)})
    return {"scenario": scenario, "policy": policy, "sensor": sensor, "seed_start": seed_start,
            "episodes": episodes, "params": dataclasses.asdict(params), "rows": rows}


def format_rows(rec: Dict) -> str:
    from .stress import stress_name

    head = f"{'stress':<20}{'samples':>9}{'z p50':>8}{'z p99':>8}{'z p99.9':>9}{'z max':>8}{'> thr':>9}{'episodes':>10}"
    lines = [head, "-" * len(head)]
    for r in rec["rows"]:
        name = stress_name(r["stress"])
        lines.append(f"{name:<20}{r['samples']:>9}{r.get('z_p50', 0):>8.2f}{r.get('z_p99', 0):>8.2f}"
                     f"{r.get('z_p99.9', 0):>9.2f}{(r['z_max'] or 0):>8.2f}{100 * r['share_above_threshold']:>8.2f}%"
                     f"{r['episodes_above_threshold']:>5}/{r['episodes']:<4}")
    return "\n".join(lines)
