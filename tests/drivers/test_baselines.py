"""IDM and FSM-TTC baseline drivers on hand-made scenes (no simulator)."""
import numpy as np

from stgat_hrl_ros.core.perception.sensor import SensorRig
from stgat_hrl_ros.core.types import CMD, EGO, EGO_FIELDS, OBJ, OBJ_FIELDS, ConflictZone, Observation, Route
from stgat_hrl_ros.drivers.baselines import FSMTTCDriver, IDMDriver, ctrv_rollout


def straight_route(zones=()):
    x = np.arange(0.0, 201.0)
    return Route(centerline=np.stack([x, np.zeros_like(x)], 1), lane_width=4.0, speed_limit=10.0,
                 route_id=0, turn=0, entry="a", exit="b", conflict_zones=list(zones))


def ego_at(x, v):
    e = np.zeros(len(EGO_FIELDS))
    e[EGO["x"]], e[EGO["speed"]], e[EGO["vx"]] = x, v, v
    e[EGO["length"]], e[EGO["width"]] = 5.0, 2.0
    return e


def car(i, x, y, yaw, v):
    o = np.zeros(len(OBJ_FIELDS))
    o[OBJ["id"]], o[OBJ["x"]], o[OBJ["y"]], o[OBJ["yaw"]] = i, x, y, yaw
    o[OBJ["vx"]], o[OBJ["vy"]] = v * np.cos(yaw), v * np.sin(yaw)
    o[OBJ["length"]], o[OBJ["width"]] = 5.0, 2.0
    return o


def test_idm_free_road_accelerates_and_stopped_leader_brakes():
    d = IDMDriver(sensor=SensorRig("surround"))
    d.reset(straight_route())
    free = d.act(Observation(0.0, ego_at(10.0, 5.0), np.zeros((0, len(OBJ_FIELDS)))))
    assert free[CMD["throttle"]] > 0.2 and free[CMD["brake"]] == 0.0
    blocked = d.act(Observation(0.1, ego_at(10.0, 8.0), car(1, 22.0, 0.0, 0.0, 0.0)[None]))
    assert blocked[CMD["brake"]] > 0.5 and blocked[CMD["throttle"]] == 0.0
    # the same stopped car one lane over (4 m left) is not a leader
    side = d.act(Observation(0.2, ego_at(10.0, 8.0), car(1, 22.0, 4.0, 0.0, 0.0)[None]))
    assert side[CMD["brake"]] == 0.0


def test_fsm_yields_to_crossing_traffic_then_goes_when_clear():
    zone = ConflictZone(s_start=40.0, s_end=46.0, ego_has_priority=False, kind="cross")
    d = FSMTTCDriver(sensor=SensorRig("surround"))
    d.reset(straight_route([zone]))
    # a car 20 m to the right of the zone driving north at 10 m/s reaches it in ~2 s
    crossing = car(7, 43.0, -20.0, np.pi / 2, 10.0)[None]
    cmd = d.act(Observation(0.0, ego_at(10.0, 8.0), crossing))
    assert d.state == "YIELD" and cmd[CMD["brake"]] > 0.0
    # the same car already past the zone and driving away: gap accepted after clear_frames
    gone = car(7, 43.0, 20.0, np.pi / 2, 10.0)[None]
    for k in range(5):
        cmd = d.act(Observation(0.1 * (k + 1), ego_at(10.0, 2.0), gone))
    assert d.state == "GO" and cmd[CMD["throttle"]] > 0.0


def test_ctrv_rollout_closed_form_circle():
    p = ctrv_rollout([0.0], [0.0], [0.0], [10.0], [0.5], horizon=np.pi / 0.5, dt=np.pi / 0.5 / 4)
    # half a circle of radius 20 m ends at (0, 40)
    np.testing.assert_allclose(p[0, -1], [0.0, 40.0], atol=1e-9)
