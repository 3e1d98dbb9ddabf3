"""Episode recording for the ST-GAT data set: drive one seeded simulator episode with a baseline
ego driver and keep every frame (core.prediction.dataset's episode layout); `collect_episodes`
writes a data set of them (behind `stgat-hrl collect`)."""
from __future__ import annotations

from dataclasses import asdict
from typing import Dict, Optional

from ..core.prediction.dataset import FORMAT, frames_to_arrays, split_of
from ..core.types import DT
from ..drivers.registry import make_driver
from ..sim import make_env
from ..sim.signals import DEFAULT_INTENT


def record_episode(scenario: str, seed: int, policy: str = "idm", max_steps: Optional[int] = None,
                   intent: str = DEFAULT_INTENT, signal: Optional[Dict] = None) -> Dict:
    """Run one sim episode with traffic and a baseline ego driver; return the episode arrays.
    intent / signal: what the objects' turn_signal field carries (sim.make_env's intent and its
    signal_distance_m / never_signal_share / wrong_signal_share); recorded in meta."""
    env = make_env(scenario, intent=intent, **(signal or {}))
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
                       outcome=outcome, split=split_of(seed), format=FORMAT, intent=intent)
    if intent == "signal":
        rec["meta"]["signal"] = asdict(env.signals.params)
    return rec


def episode_intent(meta: Dict) -> str:
    """The intent an episode file was recorded with ("oracle" for files from before signals)."""
    return meta.get("intent", "oracle")


def collect_episodes(out, scenario: str, episodes: int, seed_start: int = 0, policy: str = "idm",
                     max_steps: Optional[int] = None, overwrite: bool = False, progress: bool = True,
                     intent: str = DEFAULT_INTENT, signal: Optional[Dict] = None) -> int:
    """Record `episodes` seeded episodes of `scenario` (or "synthetic") into OUT/<split>/ (one npz
    each, split by seed range: core.prediction.dataset.split_of); existing files are kept unless
    overwrite. intent / signal: see record_episode. Returns the number of newly written frames."""
    from pathlib import Path

    from ..core.prediction import dataset as pdata

    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        tqdm = None
    out = Path(out)
    seeds = range(seed_start, seed_start + episodes)
    it = tqdm(seeds, desc=f"collect {scenario}", unit="ep") if (tqdm and progress) else seeds
    n_frames = 0
    for seed in it:
        path = out / pdata.split_of(seed) / f"{scenario}_s{seed}.npz"
        if path.exists() and not overwrite:
            continue
        rec = pdata.synthetic_episode(seed) if scenario == "synthetic" else record_episode(
            scenario, seed, policy=policy, max_steps=max_steps, intent=intent, signal=signal)
        pdata.save_episode(path, rec)
        n_frames += len(rec["t"])
    return n_frames
