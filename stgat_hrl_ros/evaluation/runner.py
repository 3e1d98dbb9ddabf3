"""The episode runner behind `stgat-hrl evaluate`: seeded episodes, optional worker processes, and
the result record (evaluation.records) shared with the ROS bridge's JSON output."""
from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Dict, Iterable, List, Optional

from ..core.perception.sensor import TRACK_MEMORY_S
from .records import summarise


@dataclass(frozen=True)
class EpisodeSpec:
    scenario: str
    policy: str
    seed: int
    vehicles: Optional[int] = None
    sensor: str = "front"
    memory_s: float = TRACK_MEMORY_S
    time_limit_s: Optional[float] = None     # [s] None = the scenario's
    planner_weights: Optional[str] = None    # other SAC planner / WCSAC controller files (policies.make_driver)
    controller_weights: Optional[str] = None
    fov_deg: Optional[float] = None          # [deg] front camera FOV, None = core.sensor.FRONT_FOV_DEG


def drive_episode(env, driver, seed: int) -> Dict:
    """Reset `env` and `driver` with `seed` and drive to the outcome.
    Returns {seed, outcome, sim_time_s, steps} (one entry of episodes_detail)."""
    obs, info = env.reset(seed=seed)
    driver.reset(info["route"], seed)
    steps = 0
    while True:
        obs, _, terminated, truncated, info = env.step(driver.act(obs))
        steps += 1
        if terminated or truncated:
            break
    return {"seed": seed, "outcome": info["outcome"], "sim_time_s": round(float(info["sim_time_s"]), 3),
            "steps": steps}


def run_episode(spec: EpisodeSpec) -> Dict:
    """Drive one seeded episode (fresh env and driver) to its outcome; see drive_episode."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from ..drivers.registry import make_driver
    from ..sim import make_env

    env = make_env(spec.scenario, vehicles=spec.vehicles, time_limit_s=spec.time_limit_s)
    fov = {} if spec.fov_deg is None else {"fov_deg": spec.fov_deg}
    driver = make_driver(spec.policy, scenario=spec.scenario, sensor=spec.sensor, memory_s=spec.memory_s,
                         planner_weights=spec.planner_weights, controller_weights=spec.controller_weights, **fov)
    result = drive_episode(env, driver, spec.seed)
    env.close()
    return result


def evaluate(scenario: str, policy: str, episodes: int, seed_start: int, workers: int = 1,
             vehicles: Optional[int] = None, sensor: str = "front", progress: bool = True,
             memory_s: float = TRACK_MEMORY_S, time_limit_s: Optional[float] = None,
             planner_weights: Optional[str] = None, controller_weights: Optional[str] = None,
             fov_deg: Optional[float] = None) -> Dict:
    """Run `episodes` seeds starting at `seed_start`; `workers` > 1 uses separate processes.
    time_limit_s: [s] episode limit, None = the scenario's (sim.DEFAULT_TIME_LIMIT_S); always recorded.
    fov_deg: [deg] the front camera's field of view, None = 90 (recorded only when given).
    planner_weights / controller_weights: other files for the hierarchical policies (recorded
    with their sha256 when given; checked by building one driver before any episode runs)."""
    from tqdm import tqdm

    from ..sim import DEFAULT_TIME_LIMIT_S

    extra = {"time_limit_s": DEFAULT_TIME_LIMIT_S[scenario] if time_limit_s is None else float(time_limit_s)}
    if fov_deg is not None:
        from ..core.perception.sensor import check_front_fov

        extra["fov_deg"] = check_front_fov(sensor, fov_deg)   # checked before any episode
    if planner_weights or controller_weights:
        from ..core.files import sha256_file
        from ..drivers.registry import make_driver

        make_driver(policy, scenario=scenario, sensor=sensor, memory_s=memory_s,
                    planner_weights=planner_weights, controller_weights=controller_weights)
        for key, path in (("planner_weights", planner_weights), ("controller_weights", controller_weights)):
            if path:
                extra[key] = {"path": str(path), "sha256": sha256_file(path)}
    specs = [EpisodeSpec(scenario, policy, seed_start + i, vehicles, sensor, memory_s, time_limit_s,
                         planner_weights, controller_weights, extra.get("fov_deg")) for i in range(episodes)]
    bar = tqdm(total=len(specs), desc=f"{policy}@{scenario}", disable=not progress, unit="ep")
    details: List[Dict] = []

    def _tick(results: Iterable[Dict]):
        for r in results:
            details.append(r)
            bar.update(1)
            bar.set_postfix(success=f"{sum(d['outcome'] == 'success' for d in details) / len(details):.3f}")

    if workers <= 1:
        _tick(run_episode(s) for s in specs)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            _tick(pool.map(run_episode, specs, chunksize=max(1, len(specs) // (workers * 8))))
    bar.close()
    return summarise(scenario, policy, seed_start, details, sensor=sensor, vehicles=vehicles, memory_s=memory_s,
                     **extra)
