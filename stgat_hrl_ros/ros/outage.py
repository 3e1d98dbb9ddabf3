"""Command outages in-process: the stack's commands lost for `outage_s` of sim time from a given
moment of an episode while the bridge's command watchdog (ros/watchdog.py, the same class the
bridge runs) drives, the stack itself running on -- or, variant `full-brake`, replaced by the
controller_node's answer to stale inputs (safe_command: full brake, wheels straight), which is
what an upstream stage's fault puts on /control/command. Deterministic and free of real time, so the
minimal-risk manoeuvre's variants are compared on the very same (seed, moment) pairs; the fault
bench (ros/faults.py) is the test of the real graph, this is the A/B of the MRM.

    stgat-hrl bench outage --scenario roundabout --policy gat-hrl --seeds 40 --seed-start 50000 \
        --outage-s 3 --every-s 3 --json results/outage/roundabout-gat-hrl.json

For each seed: the episode without an outage (through the watchdog, which passes fresh commands
unchanged, so it is the plain in-process episode), then one episode per outage moment
first_s, first_s + every_s, ... (while the outage ends 0.5 s before the plain episode does), once
per MRM variant. Counted per variant: outcomes of the outage episodes against the plain
episode's (all of them, and those that end during the outage or within NEAR_S after it: a
collision long after the stack took over again is as much the chaos of a perturbed episode as
the manoeuvre's doing), and the take-overs that rolled clear of a conflict zone.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Dict, List, Optional, Sequence

import numpy as np

from ..core.types import DT, EGO, safe_command
from .watchdog import CommandWatchdog, WatchdogParams

NEAR_S = 2.0    # [s sim] an episode that ends this soon after its outage ends is the outage's doing

# the MRM variants compared (WatchdogParams fields); "straight" is the MRM before lane keeping
VARIANTS: Dict[str, Dict[str, bool]] = {
    "straight": {"follow_lane": False, "clear_zones": False},
    "lane": {"follow_lane": True, "clear_zones": False},
    "lane+zones": {"follow_lane": True, "clear_zones": True},
    "full-brake": {},    # not the MRM: the controller's answer to stale inputs (SUBSTITUTES)
}
# variants whose outage is not silence but this command, sent as valid: the controller_node answers
# frames whose inputs went stale (an upstream stage down) with core.types.safe_command()
SUBSTITUTES = {"full-brake": safe_command}


class OutageDriver:
    """`driver` behind the bridge's command watchdog; its commands are lost in [t_from, t_to)."""

    def __init__(self, driver, params: WatchdogParams, t_from: float = np.inf, t_to: float = np.inf,
                 substitute: Optional[np.ndarray] = None):
        self.driver, self.t_from, self.t_to, self.substitute = driver, t_from, t_to, substitute
        self.wd = CommandWatchdog(params)
        self.newest = None
        self.takeover_speed: Optional[float] = None
        self.cleared = False

    def reset(self, route, seed: int) -> None:
        self.driver.reset(route, seed)
        self.wd.reset(route)
        self.newest = None

    def act(self, obs) -> np.ndarray:
        cmd = self.driver.act(obs)
        t = float(obs.t)
        if not (self.t_from - 1e-9 <= t < self.t_to - 1e-9):
            self.newest = (t, np.asarray(cmd, dtype=np.float64))
        elif self.substitute is not None:
            self.newest = (t, np.asarray(self.substitute, dtype=np.float64))
        before = self.wd.takeovers
        out = self.wd.filter(t, DT, self.newest, obs.ego, obs.objects)
        if self.wd.takeovers > before and self.takeover_speed is None:
            self.takeover_speed = float(obs.ego[EGO["speed"]])
        self.cleared |= self.wd.clearing
        return out


def outage_times(duration_s: float, first_s: float, every_s: float, outage_s: float) -> List[float]:
    """The outage moments of an episode that lasts duration_s without one."""
    out, t = [], first_s
    while t + outage_s <= duration_s - 0.5 + 1e-9:
        out.append(round(t, 3))
        t += every_s
    return out


def run_seed(job: Dict) -> Dict:
    """One seed: the plain episode, then every outage moment under every variant (a Ray task's item)."""
    from ..scaleout import one_thread

    one_thread()
    from ..evaluation.runner import EpisodeSpec, build_driver, drive_episode
    from ..sim import make_env

    spec = EpisodeSpec(job["scenario"], job["policy"], job["seed"], time_limit_s=job["time_limit_s"])
    env = make_env(spec.scenario, time_limit_s=spec.time_limit_s)
    base = WatchdogParams()
    plain = drive_episode(env, OutageDriver(build_driver(spec), base), spec.seed)
    rows = []
    for t0 in outage_times(plain["sim_time_s"], job["first_s"], job["every_s"], job["outage_s"]):
        for name in job["variants"]:
            sub = SUBSTITUTES[name]() if name in SUBSTITUTES else None
            d = OutageDriver(build_driver(spec), replace(base, **VARIANTS[name]), t0, t0 + job["outage_s"], sub)
            r = drive_episode(env, d, spec.seed)
            rows.append({"t": t0, "variant": name, "outcome": r["outcome"], "sim_time_s": r["sim_time_s"],
                         "ended_near_outage": r["sim_time_s"] <= t0 + job["outage_s"] + NEAR_S + 1e-9,
                         "takeover_speed": d.takeover_speed, "cleared_zone": bool(d.cleared)})
    env.close()
    return {"seed": spec.seed, "outcome": plain["outcome"], "sim_time_s": plain["sim_time_s"], "outages": rows}


def summarise(seeds: Sequence[Dict], variants: Sequence[str]) -> Dict:
    """Per variant: outage episodes, their outcomes, and those whose plain episode succeeded."""
    out = {}
    for name in variants:
        rows = [(s, r) for s in seeds for r in s["outages"] if r["variant"] == name]
        ok = [(s, r) for s, r in rows if s["outcome"] == "success"]
        count = lambda xs: {o: sum(r["outcome"] == o for _, r in xs) for o in sorted({r["outcome"] for _, r in xs})}  # noqa: E731
        out[name] = {"outages": len(rows), "outcomes": count(rows), "plain_success": len(ok),
                     "plain_success_outcomes": count(ok),
                     "success_to_collision": sorted([s["seed"], r["t"]] for s, r in ok if r["outcome"] == "collision"),
                     # collisions during the outage or within NEAR_S of its end (later ones are the
                     # episode's chaos after recovery as much as the manoeuvre's)
                     "success_to_collision_near": sorted([s["seed"], r["t"]] for s, r in ok
                                                         if r["outcome"] == "collision" and r["ended_near_outage"]),
                     "cleared_zone": sum(r["cleared_zone"] for _, r in rows)}
    return out


def bench_outage(scenario: str, policy: str, seeds: int, seed_start: int, outage_s: float, every_s: float,
                 first_s: float = 2.0, time_limit_s: Optional[float] = None, workers: int = 1,
                 variants: Sequence[str] = tuple(VARIANTS)) -> Dict:
    from tqdm import tqdm

    from ..scaleout import ray_map

    unknown = sorted(set(variants) - set(VARIANTS))
    if unknown:
        raise ValueError(f"unknown MRM variant {', '.join(unknown)}; known: {', '.join(VARIANTS)}")
    if outage_s <= 0 or every_s <= 0:
        raise ValueError(f"outage_s and every_s must be > 0, got {outage_s}, {every_s}")
    jobs = [{"scenario": scenario, "policy": policy, "seed": seed_start + i, "time_limit_s": time_limit_s,
             "first_s": first_s, "every_s": every_s, "outage_s": outage_s, "variants": list(variants)}
            for i in range(seeds)]
    it = ray_map(run_seed, jobs, workers, chunk_size=1) if workers > 1 else map(run_seed, jobs)
    done = list(tqdm(it, total=len(jobs), desc=f"outages {scenario} {policy}", unit="seed"))
    return {"benchmark": "outage", "scenario": scenario, "policy": policy, "seed_start": seed_start, "seeds": seeds,
            "outage_s": outage_s, "every_s": every_s, "first_s": first_s, "time_limit_s": time_limit_s,
            "variants": {k: VARIANTS[k] for k in variants}, "watchdog": vars(WatchdogParams()),
            "summary": summarise(done, variants), "episodes": done}
