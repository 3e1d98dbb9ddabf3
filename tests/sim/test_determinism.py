"""Same seed -> identical episode, also after another scenario ran in the same process."""
import numpy as np

from stgat_hrl_ros.sim import make_env
from stgat_hrl_ros.sim.simple_driver import LaneKeepDriver


def _episode(scenario, seed, steps=120):
    env = make_env(scenario)
    obs, info = env.reset(seed=seed)
    drv = LaneKeepDriver()
    drv.reset(info["route"], seed)
    trace = [np.concatenate([obs.ego, obs.objects.ravel()])]
    for _ in range(steps):
        obs, _, term, trunc, info = env.step(drv.act(obs))
        trace.append(np.concatenate([obs.ego, obs.objects.ravel()]))
        if term or trunc:
            break
    return info["route"].route_id if "route" in info else None, trace


def test_same_seed_same_episode_across_scenarios():
    _, a = _episode("roundabout", 11)
    _, other = _episode("fiveway", 11)
    _, b = _episode("roundabout", 11)
    _, c = _episode("fiveway", 11)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))
    assert len(other) == len(c) and all(np.array_equal(x, y) for x, y in zip(other, c))


def test_routes_vary_with_seed():
    env = make_env("fiveway", vehicles=0)
    ids = set()
    for seed in range(12):
        _, info = env.reset(seed=seed)
        ids.add((info["route"].entry, info["route"].exit))
    assert len(ids) >= 5
