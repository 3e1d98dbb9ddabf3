"""Background-traffic-only runs (no ego): the collision statistics of `stgat-hrl traffic`."""
from __future__ import annotations

from typing import Callable, Optional

import numpy as np

from .env import DEFAULT_VEHICLES
from .network import get_map
from .traffic import TrafficRoad


def run_traffic(scenario: str, sim_seconds: float, seed: int, vehicles: Optional[int] = None,
                dt: float = 0.1, progress: Optional[Callable[[float], None]] = None) -> dict:
    """Simulate traffic alone for `sim_seconds`; return spawn / collision counts.

    `vehicles_in_collisions` counts distinct vehicles involved in at least one collision.
    """
    smap = get_map(scenario)
    k = DEFAULT_VEHICLES[scenario] if vehicles is None else int(vehicles)
    road = TrafficRoad(smap, np.random.default_rng(seed), k)
    road.populate()
    steps = int(round(sim_seconds / dt))
    counts = []
    max_wait = 0.0
    for i in range(steps):
        road.step(dt)
        counts.append(road.count)
        if road.count:
            max_wait = max(max_wait, float(np.max(road.wait)))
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
    }
