"""Where a policy's time goes (behind `stgat-hrl time-budget`): the successful episodes of an
evaluation record driven again (runner.spec_from_record, as `stgat-hrl collisions` does) and each
one's time split by the ego's speed:

    stopped_s     speed < 0.3 m/s
    crawl_s       0.3 <= speed < 3 m/s
    moving_speed  mean speed [m/s] over the frames at >= 3 m/s

with the share of frames that brake (command brake > 0), the share on which the AEB shield acted
(drivers whose controller has one) and the mean speed the plan asks for at its end (plan.v[-1],
every frame; the rule planner's is the route's curve-limited speed). t50 / the paper's measures
stay with the record (evaluation.records); this says why a t50 is what it is.
A replay on another CPU can end differently from the record (torch's floats differ): each row
reports the outcome it drove, and only the replays that succeeded are summarised.
"""
from __future__ import annotations

from typing import Callable, Dict, List, Optional

import numpy as np

STOPPED = 0.3   # [m/s]
CRAWL = 3.0     # [m/s]


class _Recorder:
    """A driver wrapped so that runner.drive_episode's loop also records, per frame, the ego's speed,
    whether the command brakes, whether the AEB acted and the plan's end speed."""

    def __init__(self, driver):
        from ..core.types import CMD, EGO

        self.driver, self._brake, self._speed = driver, CMD["brake"], EGO["speed"]
        self.staged = hasattr(driver, "step")     # a core.pipeline.Pipeline: its Frame has the plan
        self.speeds, self.brakes, self.aeb, self.plan_v = [], [], [], []

    def reset(self, route, seed: int = 0) -> None:
        self.driver.reset(route, seed)

    def act(self, obs):
        if self.staged:
            fr = self.driver.step(obs)
            cmd = fr.command
            self.plan_v.append(float(fr.plan.v[-1]))
        else:
            cmd = self.driver.act(obs)
        self.speeds.append(float(obs.ego[self._speed]))
        self.brakes.append(float(cmd[self._brake]) > 0.0)
        self.aeb.append(bool(getattr(getattr(self.driver, "controller", None), "aeb_active", False)))
        return cmd


def episode_budget(rec: Dict, seed: int) -> Dict:
    """Episode `seed` of record `rec` driven again, its time split by speed (module docstring)."""
    from ..scaleout import one_thread
    from .runner import build_driver, build_env, drive_episode, spec_from_record

    one_thread()       # as runner.run_episode: one torch thread per episode
    spec = spec_from_record(rec, seed)
    env = build_env(spec)
    rec_drv = _Recorder(build_driver(spec))
    out = drive_episode(env, rec_drv, seed)
    env.close()
    v = np.asarray(rec_drv.speeds)
    dt = float(env.dt)
    moving = v >= CRAWL
    return {"seed": int(seed), "outcome": out["outcome"], "sim_time_s": out["sim_time_s"],
            "stopped_s": round(float((v < STOPPED).sum() * dt), 2),
            "crawl_s": round(float(((v >= STOPPED) & (v < CRAWL)).sum() * dt), 2),
            "moving_speed": round(float(v[moving].mean()), 3) if moving.any() else None,
            "braking_share": round(float(np.mean(rec_drv.brakes)), 4),
            "aeb_share": round(float(np.mean(rec_drv.aeb)), 4),
            "plan_end_speed": round(float(np.mean(rec_drv.plan_v)), 3) if rec_drv.plan_v else None}


def summarise(rows: List[Dict]) -> Dict:
    """Means over the replays that succeeded (None where none did or a driver has no plan)."""
    ok = [r for r in rows if r["outcome"] == "success"]

    def mean(key: str) -> Optional[float]:
        xs = [r[key] for r in ok if r[key] is not None]
        return round(float(np.mean(xs)), 3) if xs and len(xs) == len(ok) else None

    return {"replayed": len(rows), "succeeded": len(ok),
            "t50_s": round(float(np.median([r["sim_time_s"] for r in ok])), 2) if ok else None,
            **{k: mean(k) for k in ("sim_time_s", "stopped_s", "crawl_s", "moving_speed", "braking_share",
                                     "aeb_share", "plan_end_speed")}}


def time_budget(rec: Dict, episodes: Optional[int] = None, on_row: Optional[Callable[[Dict], None]] = None) -> Dict:
    """The first `episodes` successes of record `rec` (all if None) replayed; {rows, summary}."""
    seeds = [d["seed"] for d in rec["episodes_detail"] if d["outcome"] == "success"]
    rows = []
    for seed in seeds[:episodes]:
        rows.append(episode_budget(rec, seed))
        if on_row is not None:
            on_row(rows[-1])
    return {"scenario": rec["scenario"], "policy": rec["policy"], "rows": rows, "summary": summarise(rows)}
