"""The learned stages' state fields: the map-aware state, the paper's mapless one (eq. 5 / eq. 6),
and the no-risk ablation read exactly the components they name and nothing else."""
import dataclasses

import numpy as np
import pytest

from stgat_hrl_ros.core.control.wcsac_controller import (CONTROLLER_FIELDS, NO_DIST_CONTROLLER_FIELDS,
                                                          NO_RISK_CONTROLLER_FIELDS,
                                                         WCSACController, WCSACControllerParams)
from stgat_hrl_ros.core.planning.rule import PlannerStage
from stgat_hrl_ros.core.planning.sac_planner import MAPLESS_PLANNER_FIELDS, PLANNER_FIELDS, SACPlanner
from stgat_hrl_ros.core.risk import RiskAssessment
from stgat_hrl_ros.core.types import ConflictZone
from stgat_hrl_ros.sim import make_env


@pytest.fixture(scope="module")
def world():
    env = make_env("fiveway")
    obs, info = env.reset(seed=100003)
    for _ in range(20):                               # drive a little so speed / accel are not zero
        obs, *_ = env.step(np.array([0.0, 0.4, 0.0, 0.0]))
    return obs, info["route"]


def _planner_state(route, ego, fields):
    p = SACPlanner(None, context="none", scenario="fiveway", fields=fields)
    p.reset(route)
    return p.state(ego, np.zeros(0))


def test_mapless_planner_state_is_eq5_of_the_map_aware_state(world):
    obs, route = world
    full = _planner_state(route, obs.ego, PLANNER_FIELDS)
    mapless = _planner_state(route, obs.ego, MAPLESS_PLANNER_FIELDS)
    assert mapless.shape == (8,)
    np.testing.assert_array_equal(mapless, full[[PLANNER_FIELDS.index(f) for f in MAPLESS_PLANNER_FIELDS]])


def test_mapless_planner_does_not_read_the_conflict_zones(world):
    obs, route = world
    s_ego = 30.0
    moved = dataclasses.replace(route, conflict_zones=[ConflictZone(s_ego + 5.0, s_ego + 15.0, False)])
    none = dataclasses.replace(route, conflict_zones=[])
    a, b = (_planner_state(r, obs.ego, PLANNER_FIELDS) for r in (moved, none))
    assert not np.array_equal(a, b)                     # the map-aware planner sees the yield zone
    a, b = (_planner_state(r, obs.ego, MAPLESS_PLANNER_FIELDS) for r in (moved, none))
    np.testing.assert_array_equal(a, b)                 # the mapless one does not


def test_unknown_state_field_is_refused_by_name(world):
    with pytest.raises(ValueError, match="yield_distance"):
        SACPlanner(None, fields=("progress", "yield_distance"))
    with pytest.raises(ValueError, match="bogus"):
        WCSACController(None, fields=("v", "bogus"))


def _risk(r, ttc, md):
    return RiskAssessment(risk=r, per_step_cost=np.zeros(30), agent_risk=np.zeros(0), first_conflict_time=ttc,
                          first_conflict_index=-1, first_conflict_step=-1, min_distance=md, min_gap=md,
                          motion_conflict_time=np.inf)


def _controller_state(world, fields):
    """state(risk) of a WCSAC controller with `fields` on the world's frame and a rule plan."""
    obs, route = world
    rule = PlannerStage("rule")
    rule.reset(route)
    plan = rule.step(obs.t, obs.ego, np.zeros(0))
    c = WCSACController(None, context="none", fields=fields)
    c.reset(route)
    return lambda risk: c.state(obs.t, obs.ego, plan, np.zeros(0), risk)


def test_no_risk_controller_state_ignores_the_risk_module(world):
    calm, alarm = _risk(0.0, np.inf, np.inf), _risk(0.9, 0.4, 3.0)
    for fields, reads_risk in ((CONTROLLER_FIELDS, True), (NO_RISK_CONTROLLER_FIELDS, False)):
        state = _controller_state(world, fields)
        a, b = state(calm), state(alarm)
        assert a.shape == (len(fields),)
        assert (not np.array_equal(a, b)) == reads_risk


def test_no_dist_controller_state_reads_conflicts_but_not_the_closest_distance(world):
    state = _controller_state(world, NO_DIST_CONTROLLER_FIELDS)
    far, near = _risk(0.0, np.inf, 25.0), _risk(0.0, np.inf, 4.0)     # a neighbour closing in, no conflict
    assert np.array_equal(state(far), state(near))
    assert not np.array_equal(state(far), state(_risk(0.6, 1.0, 25.0)))
    full = _controller_state(world, CONTROLLER_FIELDS)
    assert not np.array_equal(full(far), full(near))


def test_mapless_stall_breaker_has_no_yield_lines(world):
    _, route = world
    route = dataclasses.replace(route, conflict_zones=[ConflictZone(40.0, 50.0, False)])
    on = WCSACController(None, params=WCSACControllerParams(aeb_time=1.0, stall_s=4.0))
    off = WCSACController(None, params=WCSACControllerParams(aeb_time=1.0, stall_s=4.0, breaker_reads_map=False))
    on.reset(route)
    off.reset(route)
    assert on.breaker._zones == [(40.0, 50.0)] and off.breaker._zones == []
