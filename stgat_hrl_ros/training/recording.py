"""Episode recording for the ST-GAT data set: drive one seeded simulator episode with a baseline
ego driver and keep every frame (core.prediction.dataset's episode layout)."""
from __future__ import annotations

from typing import Dict, Optional

from ..core.prediction.dataset import FORMAT, frames_to_arrays, split_of
from ..core.types import DT
from ..drivers.registry import make_driver
from ..sim import make_env


def record_episode(scenario: str, seed: int, policy: str = "idm", max_steps: Optional[int] = None) -> Dict:
    """Run one sim episode with traffic and a baseline ego driver; return the episode arrays."""
    env = make_env(scenario)
    try:
        obs, info = env.reset(seed=int(seed))
        driver = make_driver(policy, scenario=scenario)
        driver.reset(info["route"], int(seed))
        frames = [obs]
        outcome = None
        steps = 0
        while True:
            cmd = driver.act(obs)
            obs, _, terminated, truncated, info = env.step(cmd)
            frames.append(obs)
            steps += 1
            outcome = info.get("outcome")
            if terminated or truncated or (max_steps is not None and steps >= max_steps):
                break
    finally:
        if hasattr(env, "close"):
            env.close()
    rec = frames_to_arrays(frames)
    rec["meta"] = dict(scenario=scenario, seed=int(seed), policy=policy, dt=float(getattr(env, "dt", DT)),
                       outcome=outcome, split=split_of(seed), format=FORMAT)
    return rec
