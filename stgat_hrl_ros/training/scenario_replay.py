"""Prioritised scenarios: the training episodes that failed are driven again.

A driver that succeeds in 95 % of its episodes learns from 5 % of them; the rest teach it what it
already does. Prioritised level replay (Jiang, Grefenstette and Rocktäschel, ICML 2021) replays the
levels with the most to learn from; here a level is a (seed, scenario) pair, fully determined by
the seed, and "most to learn from" is the plainest signal there is: the episode did not succeed.

Episode e of a run is either fresh, seed `seed_base + e` and scenario e mod (number of scenarios)
as without replay, or, with probability `replay_share` while the pool is not empty, a replay of a
pool entry. The draw for episode e comes from a generator seeded with (run seed, e), so a run's
schedule is a function of its seed and of the outcomes alone: the local loop and every rollout
worker make the same choice for the same episode and the same pool, and a resumed run continues it
(the pool lives in the run's checkpointed state). A failed episode's (seed, scenario) enters the
pool (the oldest entry leaves beyond `replay_pool`); an entry leaves after `replay_solved`
successes in a row when replayed.

Configuration keys (params/hrl_training.yaml): replay_share (0 = off, the default), replay_pool,
replay_solved. Fresh episodes keep the seeds below the validation range: a replay only repeats a
training seed.
"""
from __future__ import annotations

from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

Level = Tuple[int, str]      # (seed, scenario)


def replay_config(cfg: Dict) -> Dict:
    """The replay settings of a training configuration, checked."""
    share = float(cfg.get("replay_share", 0.0))
    if not 0.0 <= share < 1.0:
        raise ValueError(f"replay_share must be in [0, 1), got {share}")
    pool, solved = int(cfg.get("replay_pool", 500)), int(cfg.get("replay_solved", 2))
    if pool < 1 or solved < 1:
        raise ValueError(f"replay_pool and replay_solved must be >= 1, got {pool} and {solved}")
    return {"share": share, "pool": pool, "solved": solved, "seed": int(cfg["seed"]),
            "seed_base": int(cfg["seed_base"])}


def choose(rc: Dict, episode: int, pool: Sequence[Sequence], scenarios: Sequence[str]) -> Tuple[int, str, bool]:
    """(seed, scenario, replayed) of episode `episode`, given the pool [[seed, scenario, streak], ...]."""
    fresh = (rc["seed_base"] + int(episode), scenarios[int(episode) % len(scenarios)], False)
    if rc["share"] <= 0.0 or not pool:
        return fresh
    rng = np.random.default_rng([rc["seed"], int(episode)])
    if rng.random() >= rc["share"]:
        return fresh
    seed, scenario = pool[int(rng.integers(len(pool)))][:2]
    return int(seed), str(scenario), True


def record(rc: Dict, pool: List[List], seed: int, scenario: str, outcome: str, replayed: bool) -> None:
    """Update the pool in place with one finished episode."""
    key = [int(seed), str(scenario)]
    idx = next((i for i, p in enumerate(pool) if p[:2] == key), None)
    if outcome != "success":
        if idx is None:
            pool.append(key + [0])
            del pool[:max(0, len(pool) - rc["pool"])]
        else:
            pool[idx][2] = 0
    elif idx is not None and replayed:
        pool[idx][2] += 1
        if pool[idx][2] >= rc["solved"]:
            del pool[idx]


class ScenarioReplay:
    """The run's view of the pool (kept in `state["replay_pool"]`, so it is checkpointed with it)."""

    def __init__(self, cfg: Dict, state: Dict, scenarios: Sequence[str]):
        self.rc, self.scenarios = replay_config(cfg), tuple(scenarios)
        self.state = state
        state.setdefault("replay_pool", [])
        state.setdefault("replayed_episodes", 0)

    @property
    def pool(self) -> List[List]:
        return self.state["replay_pool"]

    def snapshot(self) -> Optional[List[List]]:
        """A copy for the rollout workers (None when replay is off)."""
        return [list(p) for p in self.pool] if self.rc["share"] > 0 else None

    def choose(self, episode: int) -> Tuple[int, str, bool]:
        return choose(self.rc, episode, self.pool, self.scenarios)

    def record(self, seed: int, scenario: str, outcome: str, replayed: bool) -> None:
        self.state["replayed_episodes"] += int(bool(replayed))
        record(self.rc, self.pool, seed, scenario, outcome, replayed)
