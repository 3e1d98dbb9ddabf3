"""gat-hrl-mapless (drivers/registry.py, drivers/learned.py): the paper's mapless claim made
checkable. The stack is driven on a recorded five-way episode twice, once on the route as the
simulator gives it and once on the same route with its conflict zones (where the ego must
yield, the map's priorities) removed: the mapless stack gives the same commands frame for
frame (in one process, so on one CPU), while the map-aware gat-hrl does not -- the check
would catch a map input that slipped back in."""
import dataclasses

import numpy as np
import pytest

from stgat_hrl_ros.config import MAPLESS_WEIGHTS_DIR, WEIGHTS_DIR
from stgat_hrl_ros.core.planning.sac_planner import MAPLESS_PLANNER_FIELDS
from stgat_hrl_ros.core.weights import HRLWeightsError
from stgat_hrl_ros.drivers.registry import make_driver

MAPLESS_PLANNER = MAPLESS_WEIGHTS_DIR / "hrl_planner_stgat_both.pt"
pytestmark = pytest.mark.skipif(not MAPLESS_PLANNER.is_file(), reason="mapless weights not present")


def _recorded(frames=160):
    """Observations of one five-way episode driven by gat-hrl on the first test seed whose route
    has a zone where the ego must yield (a property of the simulator's seeded route draw), its
    route and seed."""
    from stgat_hrl_ros.sim import make_env

    env = make_env("fiveway")
    for seed in range(100000, 100050):
        obs, info = env.reset(seed=seed)
        route = info["route"]
        if any(not z.ego_has_priority for z in route.conflict_zones):
            break
    else:
        raise AssertionError("no route with a yield zone in 50 seeds")
    drv = make_driver("gat-hrl", scenario="fiveway")
    drv.reset(route, seed)
    out = []
    for _ in range(frames):
        out.append(obs)
        obs, _, term, trunc, _ = env.step(drv.act(obs))
        if term or trunc:
            break
    env.close()
    return route, out, seed


def _commands(policy, route, observations, seed):
    drv = make_driver(policy, scenario="fiveway")
    drv.reset(route, seed)
    return np.array([drv.act(o) for o in observations])


def test_mapless_stack_reads_no_yield_zones():
    route, observations, seed = _recorded()
    no_map = dataclasses.replace(route, conflict_zones=[])
    mapless = _commands("gat-hrl-mapless", route, observations, seed)
    np.testing.assert_array_equal(mapless, _commands("gat-hrl-mapless", no_map, observations, seed))
    # the map-aware stack on the same frames: its planner's state reads the zones
    assert not np.array_equal(_commands("gat-hrl", route, observations, seed),
                              _commands("gat-hrl", no_map, observations, seed))


def test_mapless_stack_files_and_fields():
    drv = make_driver("gat-hrl-mapless", scenario="roundabout")
    assert drv.name == "gat-hrl-mapless"
    assert tuple(drv.planner.fields) == MAPLESS_PLANNER_FIELDS
    assert drv.controller.p.breaker_reads_map is False
    assert drv.files.planner_weights == MAPLESS_PLANNER
    # the controller is the one the planner was trained against (its manifest records the sha256)
    import json

    from stgat_hrl_ros.core.files import sha256_file

    man = json.loads(MAPLESS_PLANNER.with_suffix(".json").read_text())
    assert sha256_file(drv.files.controller_weights) == man["controller_weights_sha256"]


def test_mapless_stack_refuses_a_map_planner():
    with pytest.raises(HRLWeightsError, match="trained on eq. 5's state"):
        make_driver("gat-hrl-mapless", scenario="fiveway",
                    planner_weights=str(WEIGHTS_DIR / "hrl_planner_stgat_both.pt"))
