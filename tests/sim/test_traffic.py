"""Traffic: gap acceptance keeps background traffic collision-free; zones; no class mutation."""
import numpy as np
import pytest
from highway_env.vehicle.behavior import IDMVehicle

from stgat_hrl_ros.sim import DEFAULT_VEHICLES, SCENARIOS, make_env
from stgat_hrl_ros.sim.network import get_map
from stgat_hrl_ros.sim.traffic_check import run_traffic


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_background_traffic_short_run(scenario):
    res = run_traffic(scenario, 150.0, seed=3)
    assert res["vehicles_in_collisions"] == 0
    assert res["vehicles_spawned"] > DEFAULT_VEHICLES[scenario] + 10     # continuous spawning
    assert res["vehicles_mean"] > 0.9 * DEFAULT_VEHICLES[scenario]        # density held
    assert res["max_wait_s"] < 60.0                                       # no gridlock


def test_idm_class_attributes_untouched():
    before = (IDMVehicle.COMFORT_ACC_MAX, IDMVehicle.COMFORT_ACC_MIN, IDMVehicle.DISTANCE_WANTED)
    env = make_env("fiveway")
    env.reset(seed=0)
    for _ in range(10):
        env.step(np.array([0.0, 0.0, 1.0, 0.0]))
    assert (IDMVehicle.COMFORT_ACC_MAX, IDMVehicle.COMFORT_ACC_MIN, IDMVehicle.DISTANCE_WANTED) == before


def test_traffic_speeds_nonnegative():
    env = make_env("roundabout")
    env.reset(seed=2)
    for _ in range(200):
        env.step(np.array([0.0, 0.0, 1.0, 0.0]))
        assert np.all(env.road.v >= 0.0)


def test_route_conflict_zones():
    rb = get_map("roundabout")
    for scenario in SCENARIOS:
        env = make_env(scenario, vehicles=0)
        for seed in range(8):
            _, info = env.reset(seed=seed)
            r = info["route"]
            assert r.turn in (-1, 0, 1) and 0 <= r.route_id < 25
            assert r.conflict_zones, "every route meets other traffic somewhere"
            for z in r.conflict_zones:
                assert 0.0 <= z.s_start <= z.s_end <= r.length + 1e-6
                assert z.kind in ("merge", "cross", "diverge")
    # roundabout: entering traffic yields (first merge on every route has no priority)
    for r in rb.routes:
        first = [z for z in rb.route_conflicts(r.index) if z[3] != "diverge"][0]
        assert first[2] is False
    # five-way: the major road through movements never yield; minor-road left turns always do
    fw = get_map("fiveway")
    for r in fw.routes:
        zones = [z for z in fw.route_conflicts(r.index) if z[3] != "diverge"]
        if {r.entry, r.exit} == {"east", "west"}:
            assert all(z[2] for z in zones)
        if r.entry in ("south", "northeast", "northwest") and r.turn == 1:
            assert any(not z[2] for z in zones)


def test_traffic_queues_behind_a_stopped_ego():
    env = make_env("fiveway", vehicles=25)
    obs, info = env.reset(seed=6)
    for _ in range(400):
        env.step(np.array([0.0, 0.0, 1.0, 0.0]))       # ego stands on its entry lane
        assert not env.vehicle.crashed
    road = env.road
    same_lane = [i for i in range(road.count)
                 if get_map("fiveway").routes[road.r[i]].lanes[0] == get_map("fiveway").routes[road.ego_route].lanes[0]]
    behind = [i for i in same_lane if road.s[i] < road.ego_s]
    assert behind and all(road.v[i] < 0.5 for i in behind)
