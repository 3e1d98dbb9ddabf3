"""The blocked-lane pass (core/planning/blocked.py): a vehicle standing in the route lane ahead for
no visible reason is passed in the adjacent lane when that lane is free; queues, waits at a zone,
a filled lane and short stands are not."""
import numpy as np
import pytest

from stgat_hrl_ros.core.perception.features import GraphHistory
from stgat_hrl_ros.core.planning.blocked import BlockedLanePass, PassParams
from stgat_hrl_ros.core.types import EGO_FIELDS, OBJ_FIELDS, AdjacentLane, ConflictZone, Route

XY = np.stack([np.linspace(0, 200, 401), np.zeros(401)], axis=1)    # straight route along +x


def _route(zones=(), lanes=((0.0, 60.0, 4.0),)):
    return Route(centerline=XY, lane_width=4.0, speed_limit=10.0, route_id=0, turn=0, entry="a", exit="b",
                 conflict_zones=[ConflictZone(a, b, False, "merge") for a, b in zones],
                 adjacent_lanes=[AdjacentLane(*x) for x in lanes])


def _graph(objs, ego_x=10.0):
    """objs: (id, x, y, v along +x)."""
    ego = np.zeros(len(EGO_FIELDS))
    ego[EGO_FIELDS.index("x")] = ego_x
    rows = []
    for vid, x, y, v in objs:
        r = np.zeros(len(OBJ_FIELDS))
        r[OBJ_FIELDS.index("id")] = vid
        r[OBJ_FIELDS.index("x")], r[OBJ_FIELDS.index("y")], r[OBJ_FIELDS.index("vx")] = x, y, v
        r[OBJ_FIELDS.index("length")], r[OBJ_FIELDS.index("width")] = 5.0, 2.0
        rows.append(r)
    h = GraphHistory(T_h=2)
    h.push(0.0, ego, np.array(rows).reshape(-1, len(OBJ_FIELDS)))
    return h.graph()


def _run(passer, objs, t_end=4.0, ego_x=10.0, d=0.0, t0=0.0):
    out = None
    for t in np.arange(t0, t_end + 1e-9, 0.5):
        out = passer.step(float(t), ego_x, d, _graph(objs, ego_x))
    return out


STALLED = (7, 30.0, 0.0, 0.0)        # 20 m ahead in the route lane, standing


def test_a_vehicle_standing_long_enough_in_the_lane_is_passed_in_the_free_lane_beside():
    p = BlockedLanePass()
    p.reset(_route())
    # standing 1 s: not yet a blocker, but the ego keeps the room a pass needs: it stops 8 m behind
    # (20 m centre to centre - 2.5 - 2.5 - 8 = 7 m to go, at 2 m/s^2: sqrt(28) m/s)
    assert _run(p, [STALLED], t_end=1.0) == (None, pytest.approx(np.sqrt(28.0)))
    assert _run(p, [STALLED], t0=1.0, t_end=1.0, ego_x=17.0)[1] == 0.0         # at that gap: stop
    d_end, v_cap = _run(p, [STALLED], t0=1.5, t_end=1.5)            # 1.5 s
    assert d_end == 4.0 and 1.0 <= v_cap <= PassParams().pass_speed_mps and p.passes == 1
    # moving over near it: the speed cap falls to the crawl so the move ends before its rear
    assert p.step(4.5, 22.0, 0.5, _graph([STALLED], 22.0))[1] == PassParams().crawl_mps
    # past it (rear 2 m beyond its front at 32.5 m): back to the route lane, slow until in it
    assert p.step(5.0, 38.0, 4.0, _graph([STALLED], 38.0)) == (0.0, PassParams().pass_speed_mps)
    assert p.step(5.5, 40.0, 0.3, _graph([STALLED], 40.0)) == (None, None) and p.passing is None


def test_queues_waits_at_a_zone_moving_vehicles_and_missing_lanes_are_no_blockage():
    for route, objs in [
        (_route(), [STALLED, (8, 38.0, 0.0, 0.0)]),                 # a leader 8 m ahead of it: a queue
        (_route(zones=((36.0, 44.0),)), [STALLED]),                 # a zone 6 m ahead of it: it waits there
        (_route(), [(7, 30.0, 0.0, 3.0)]),                          # it moves
        (_route(lanes=()), [STALLED]),                              # no lane beside
        (_route(lanes=((0.0, 30.0, 4.0),)), [STALLED]),             # the lane beside ends before it
    ]:
        p = BlockedLanePass()
        p.reset(route)
        assert _run(p, objs, t_end=6.0) == (None, None), (route.conflict_zones, route.adjacent_lanes, objs)
        assert p.passes == 0


def test_a_filled_lane_beside_or_traffic_closing_in_from_behind_holds_the_pass():
    for objs in ([STALLED, (9, 20.0, 4.0, 5.0)],                   # beside, ahead of the ego
                 [STALLED, (9, -15.0, 4.0, 8.0)],                  # 25 m behind at 8 m/s: 3.1 s away
                 [STALLED, (9, 44.0, 4.0, 0.0)],                   # standing 11.5 m past its front
                 ):
        p = BlockedLanePass()
        p.reset(_route())
        d_end, v_cap = _run(p, objs, t_end=6.0)
        assert d_end is None and v_cap == pytest.approx(np.sqrt(28.0)) and p.passes == 0   # waits, with room
    p = BlockedLanePass()
    p.reset(_route())
    assert _run(p, [STALLED, (9, -30.0, 4.0, 5.0)], t_end=6.0)[0] == 4.0      # 40 m behind at 5 m/s: 8 s away
    p = BlockedLanePass()
    p.reset(_route())
    assert _run(p, [STALLED, (9, 45.0, 4.0, 0.0)], t_end=6.0)[0] == 4.0       # 12.5 m past its front: free
    assert p.step(6.5, 10.0, 0.0, _graph([STALLED, (9, 45.0, 4.0, 0.0)]))[0] == 4.0   # and stays so: no call-off


def test_a_pass_not_yet_begun_is_called_off_when_the_lane_beside_fills():
    p = BlockedLanePass()
    p.reset(_route())
    assert _run(p, [STALLED])[0] == 4.0
    assert p.step(4.5, 10.0, 0.2, _graph([STALLED, (9, 12.0, 4.0, 6.0)])) == (None, None)
    assert p.passing is None


def test_plans_say_hold_behind_the_car_and_pass_from_the_move_over_until_back_in_the_lane():
    """core.planning.blocked.plan_manoeuvre, as both planners stamp it on their plans (after
    BlockedLanePass.adjust): "route" without the layer, after the return and while the hold's cap
    is above the planner's own speed; "hold" while that cap binds; "pass" while passing."""
    from stgat_hrl_ros.core.planning.blocked import plan_manoeuvre
    from stgat_hrl_ros.core.planning.rule import PlannerStage
    from stgat_hrl_ros.core.planning.sac_planner import SACPlanner
    from stgat_hrl_ros.core.types import EGO

    assert plan_manoeuvre(None) == "route"
    p = BlockedLanePass()
    p.reset(_route())
    g = _graph([STALLED])
    assert p.adjust(0.0, 10.0, 0.0, g, 0.0, 8.0) == (0.0, pytest.approx(np.sqrt(28.0)))
    assert plan_manoeuvre(p) == "hold"                       # keeps its distance: no pass yet
    assert p.adjust(0.5, 10.0, 0.0, g, 0.0, 4.0) == (0.0, 4.0)
    assert plan_manoeuvre(p) == "route"                      # the planner is slower than the cap
    assert p.adjust(1.0, 10.0, 0.0, g, 0.0, 8.0)[1] == pytest.approx(np.sqrt(28.0))
    assert plan_manoeuvre(p) == "hold"
    assert p.adjust(1.5, 10.0, 0.0, g, 0.0, 8.0)[0] == 4.0
    assert plan_manoeuvre(p) == "pass"
    p.adjust(5.0, 38.0, 4.0, _graph([STALLED], 38.0), 0.0, 8.0)
    assert plan_manoeuvre(p) == "pass"                       # returning to the route lane
    assert p.adjust(5.5, 40.0, 0.3, _graph([STALLED], 40.0), 0.0, 8.0) is None
    assert plan_manoeuvre(p) == "route"
    p.reset(_route())
    p.adjust(0.0, 10.0, 0.0, g, 0.0, 8.0)
    assert plan_manoeuvre(p) == "hold"
    p.reset(_route())
    assert plan_manoeuvre(p) == "route"                      # a new episode holds nothing yet
    # both planners' plans carry it
    ego = np.zeros(len(EGO_FIELDS))
    ego[EGO["x"]], ego[EGO["speed"]] = 10.0, 0.0
    for planner in (PlannerStage("rule", period=1),
                    SACPlanner(lambda o: np.array([0.0, 1.0]), context="none", scenario="roundabout", period=1)):
        planner.passer = BlockedLanePass()
        planner.reset(_route())
        kinds = [planner.step(t, ego, np.zeros(0), graph=_graph([STALLED])).manoeuvre
                 for t in np.arange(0.0, 2.01, 0.5)]
        assert kinds == ["hold"] * 3 + ["pass"] * 2, type(planner).__name__
