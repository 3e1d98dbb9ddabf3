"""Episode runner behind `stgat-hrl evaluate`: seeded episodes, optional worker processes, and the
result record (rates + per-episode detail) shared with the ROS bridge's JSON output."""
from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Dict, Iterable, List, Optional

from .core.sensor import TRACK_MEMORY_S
from .core.types import OUTCOMES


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
    from .policies import make_driver
    from .sim import make_env

    env = make_env(spec.scenario, vehicles=spec.vehicles, time_limit_s=spec.time_limit_s)
    fov = {} if spec.fov_deg is None else {"fov_deg": spec.fov_deg}
    driver = make_driver(spec.policy, scenario=spec.scenario, sensor=spec.sensor, memory_s=spec.memory_s,
                         planner_weights=spec.planner_weights, controller_weights=spec.controller_weights, **fov)
    result = drive_episode(env, driver, spec.seed)
    env.close()
    return result


def summarise(scenario: str, policy: str, seed_start: int, details: List[Dict], **extra) -> Dict:
    """The evaluation record: rates per outcome (they sum to 1) and the per-episode list."""
    n = len(details)
    if n == 0:
        raise ValueError("no episodes to summarise")
    unknown = {d["outcome"] for d in details} - set(OUTCOMES)
    if unknown:
        raise ValueError(f"episodes ended with unknown outcome(s) {sorted(unknown)}")
    rec = {"scenario": scenario, "policy": policy, "episodes": n, "seed_start": seed_start}
    for o in OUTCOMES:
        rec[f"{o}_rate"] = sum(d["outcome"] == o for d in details) / n
    rec["episodes_detail"] = sorted(details, key=lambda d: d["seed"])
    rec.update(extra)
    return rec


def evaluate(scenario: str, policy: str, episodes: int, seed_start: int, workers: int = 1,
             vehicles: Optional[int] = None, sensor: str = "front", progress: bool = True,
             memory_s: float = TRACK_MEMORY_S, time_limit_s: Optional[float] = None,
             planner_weights: Optional[str] = None, controller_weights: Optional[str] = None,
             fov_deg: Optional[float] = None) -> Dict:
    """Run `episodes` seeds starting at `seed_start`; `workers` > 1 uses separate processes.
    time_limit_s: [s] episode limit, None = the scenario's (recorded only when given).
    fov_deg: [deg] the front camera's field of view, None = 90 (recorded only when given).
    planner_weights / controller_weights: other files for the hierarchical policies (recorded
    with their sha256 when given; checked by building one driver before any episode runs)."""
    from tqdm import tqdm

    extra = {} if time_limit_s is None else {"time_limit_s": time_limit_s}
    if fov_deg is not None:
        from .core.sensor import check_front_fov

        extra["fov_deg"] = check_front_fov(sensor, fov_deg)   # checked before any episode
    if planner_weights or controller_weights:
        from .utils import sha256_file
        from .policies import make_driver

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


def collision_free_rate(rec: Dict) -> float:
    """The paper's success rate (sec. IV: "the ratio of collision-free episodes to the total number
    of episodes"): timeouts and off-road episodes count as successes there. Ours (success_rate) is
    stricter: the ego must also reach its exit within the time limit and stay on the road."""
    return 1.0 - float(rec["collision_rate"])


def _t50(rec: Dict) -> str:
    """Median sim time [s] of the successful episodes ('-' if none): what the success costs."""
    import statistics

    t = [d["sim_time_s"] for d in rec["episodes_detail"] if d["outcome"] == "success"]
    return f"{statistics.median(t):.1f} s" if t else "-"


def format_table(records: List[Dict]) -> str:
    """Plain-text table of evaluation records (one row per record); a '*' after the policy: it
    drove other planner/controller files than the packaged ones; a number after the sensor: a front
    camera FOV [deg] given to the evaluation (none: 90); memory: track memory [s];
    limit: a time limit given to the evaluation ('-': the scenario's); `no-coll.` is
    collision_free_rate, the paper's definition of success; t50: median time of the successes."""
    head = (f"{'scenario':<11}{'policy':<15}{'sensor':<9}{'memory':>7}{'limit':>7}{'episodes':>9}"
            f"{'success':>9}{'collision':>10}{'timeout':>9}{'offroad':>9}{'no-coll.':>10}{'t50':>8}")
    rows = [head, "-" * len(head)]
    for r in records:
        mem = r.get("memory_s")
        limit = r.get("time_limit_s")
        pol = r["policy"] + ("*" if r.get("planner_weights") or r.get("controller_weights") else "")
        sensor = r.get("sensor", "front") + (f"{r['fov_deg']:g}" if r.get("fov_deg") is not None else "")
        rows.append(f"{r['scenario']:<11}{pol:<15}{sensor:<9}"
                    f"{'-' if mem is None else f'{mem:g} s':>7}{'-' if limit is None else f'{limit:g} s':>7}"
                    f"{r['episodes']:>9}"
                    f"{100 * r['success_rate']:>8.2f}%{100 * r['collision_rate']:>9.2f}%{100 * r['timeout_rate']:>8.2f}%"
                    f"{100 * r['offroad_rate']:>8.2f}%{100 * collision_free_rate(r):>9.2f}%{_t50(r):>8}")
    return "\n".join(rows)


def load_record(path) -> Dict:
    """An evaluation record written by `stgat-hrl evaluate` (or the bridge), checked: its rates
    must be those of its episodes_detail, so a table never shows numbers the episodes do not."""
    import json

    with open(path) as f:
        rec = json.load(f)
    missing = [k for k in ("scenario", "policy", "episodes", "episodes_detail") if k not in rec]
    if missing:
        raise ValueError(f"{path}: not an evaluation record (missing {', '.join(missing)})")
    again = summarise(rec["scenario"], rec["policy"], rec.get("seed_start", 0), rec["episodes_detail"])
    for o in OUTCOMES:
        if abs(again[f"{o}_rate"] - float(rec.get(f"{o}_rate", -1.0))) > 1e-9:
            raise ValueError(f"{path}: {o}_rate {rec.get(f'{o}_rate')} does not match its episodes_detail "
                             f"({again[f'{o}_rate']})")
    if again["episodes"] != rec["episodes"]:
        raise ValueError(f"{path}: episodes {rec['episodes']} but {again['episodes']} in episodes_detail")
    return rec
