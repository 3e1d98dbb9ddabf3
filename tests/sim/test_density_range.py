"""A range of densities (`vehicles=[lo, hi]`, training over densities): each episode draws its
count from its own seed, within the range, without touching the simulator's generator."""
import numpy as np
import pytest

from stgat_hrl_ros.sim import make_env
from stgat_hrl_ros.sim.env import vehicles_range


def _count(env, seed):
    env.reset(seed=seed)
    return env.vehicles_target, len(env.road.ids)


def test_each_episode_draws_its_count_from_its_seed_within_the_range():
    env = make_env("roundabout", vehicles=[16, 40])
    counts = [_count(env, s)[0] for s in range(1000, 1030)]
    assert all(16 <= c <= 40 for c in counts) and len(set(counts)) > 8
    again = make_env("roundabout", vehicles=(16, 40))
    assert [_count(again, s)[0] for s in reversed(range(1000, 1030))] == counts[::-1]   # order does not matter


def test_the_drawn_count_is_the_fixed_count_episode():
    """An episode of the range is the episode of a fixed density equal to its draw."""
    ranged = make_env("fiveway", vehicles=[16, 40])
    n, _ = _count(ranged, 1234)
    fixed = make_env("fiveway", vehicles=n)
    fixed.reset(seed=1234)
    assert np.array_equal(fixed.road.xy, ranged.road.xy) and fixed.route.route_id == ranged.route.route_id


def test_a_fixed_count_and_none_stay_fixed():
    assert vehicles_range(None) is None and vehicles_range(28) is None
    assert make_env("roundabout", vehicles=20).vehicles_target == 20
    assert vehicles_range([16, 40]) == (16, 40) and vehicles_range((5, 5)) == (5, 5)


@pytest.mark.parametrize("bad", [[40, 16], [-1, 3], [1, 2, 3], "many"])
def test_bad_ranges_name_the_problem(bad):
    with pytest.raises(ValueError, match="vehicles"):
        make_env("roundabout", vehicles=bad)
