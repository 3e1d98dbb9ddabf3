"""Background-traffic-only runs (no ego): the collision statistics of `stgat-hrl traffic`."""
from __future__ import annotations

from typing import Callable, Mapping, Optional

import numpy as np

from .env import DEFAULT_VEHICLES
from .network import get_map
from .stress import make_traffic_stress
from .traffic import TrafficRoad


def run_traffic(scenario: str, sim_seconds: float, seed: int, vehicles: Optional[int] = None,
                dt: float = 0.1, progress: Optional[Callable[[float], None]] = None,
                stress: Optional[Mapping[str, float]] = None) -> dict:
    """Simulate traffic alone for `sim_seconds`; return spawn / collision counts.

    `vehicles_in_collisions` counts distinct vehicles involved in at least one collision.
    stress: traffic stresses {name: level} (sim/stress.py), seeded from `seed`; the record then
    names them and what they did (`stress_report`); a stalled car is left out of max_wait_s.
    """
    smap = get_map(scenario)
    k = DEFAULT_VEHICLES[scenario] if vehicles is None else int(vehicles)
    ts = make_traffic_stress(stress, seed)
    road = TrafficRoad(smap, np.random.default_rng(seed), k, stress=ts)
    road.populate()
    steps = int(round(sim_seconds / dt))
    counts = []
    max_wait = 0.0
    for i in range(steps):
        road.step(dt)
        counts.append(road.count)
        waits = road.wait if ts is None or ts.stalled_id is None else road.wait[road.ids != ts.stalled_id]
        if len(waits):
            max_wait = max(max_wait, float(np.max(waits)))
        if progress is not None and (i + 1) % 10 == 0:
            progress(10 * dt)
    st = dict(road.stats)
    spawned = st["spawned"]
    return {
        "scenario": scenario,
        "seed": int(seed),
        "sim_seconds": float(steps * dt),
        "vehicles_target": k,
        "vehicles_mean": float(np.mean(counts)) if counts else 0.0,
        "vehicles_spawned": int(spawned),
        "collisions": int(st["collisions"]),
        "vehicles_in_collisions": int(st["vehicles_in_collisions"]),
        "collision_rate": float(st["vehicles_in_collisions"] / spawned) if spawned else 0.0,
        "max_wait_s": max_wait,
        **({} if ts is None else {"stress": dict(ts.levels), "stress_report": ts.report(None)}),
    }
