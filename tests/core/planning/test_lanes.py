"""r_lane2's input: the speed each lane allows, from the perceived vehicles."""
import numpy as np
import pytest

from stgat_hrl_ros.core.frenet import FrenetFrame
from stgat_hrl_ros.core.perception.features import GraphHistory
from stgat_hrl_ros.core.planning.lanes import achievable_speed, lane_speed_gain
from stgat_hrl_ros.core.types import EGO_FIELDS, OBJ_FIELDS

W, VMAX = 4.0, 10.0
FRAME = FrenetFrame(np.stack([np.linspace(0, 200, 201), np.zeros(201)], axis=1))   # straight road along +x


def _graph(objs):
    ego = np.zeros(len(EGO_FIELDS))
    ego[EGO_FIELDS.index("x")] = 50.0
    rows = []
    for i, (x, y, yaw, v) in enumerate(objs):
        r = np.zeros(len(OBJ_FIELDS))
        r[OBJ_FIELDS.index("id")] = i
        r[OBJ_FIELDS.index("x")], r[OBJ_FIELDS.index("y")], r[OBJ_FIELDS.index("yaw")] = x, y, yaw
        r[OBJ_FIELDS.index("vx")], r[OBJ_FIELDS.index("vy")] = v * np.cos(yaw), v * np.sin(yaw)
        r[OBJ_FIELDS.index("length")], r[OBJ_FIELDS.index("width")] = 5.0, 2.0
        rows.append(r)
    h = GraphHistory(T_h=2)
    h.push(0.0, ego, np.array(rows).reshape(-1, len(OBJ_FIELDS)))
    return h.graph()


def test_empty_lane_allows_the_limit_and_a_slow_leader_less():
    assert achievable_speed(FRAME, _graph([]), 50.0, 0.0, W, VMAX) == VMAX
    g = _graph([(70.0, 0.0, 0.0, 3.0)])                 # 20 m ahead in the ego's lane at 3 m/s
    assert achievable_speed(FRAME, g, 50.0, 0.0, W, VMAX) == pytest.approx(3.0 + 15.0 / 4.0)
    assert achievable_speed(FRAME, g, 50.0, W, W, VMAX) == VMAX            # the left lane is free
    assert lane_speed_gain(FRAME, g, 50.0, 0.0, W, W, VMAX) == pytest.approx(VMAX - 6.75)
    assert lane_speed_gain(FRAME, g, 50.0, W, 0.0, W, VMAX) == pytest.approx(6.75 - VMAX)


def test_vehicles_behind_far_away_or_crossing_do_not_limit_the_lane():
    g = _graph([(45.0, 0.0, 0.0, 1.0),                  # behind the ego
                (120.0, 0.0, 0.0, 1.0),                 # beyond the look-ahead
                (60.0, 0.0, np.pi / 2, 1.0),            # crossing the lane
                (60.0, 2 * W, 0.0, 1.0)])               # two lanes over
    assert achievable_speed(FRAME, g, 50.0, 0.0, W, VMAX) == VMAX


def test_the_nearest_binding_leader_counts():
    g = _graph([(56.0, 0.3, 0.0, 8.0), (80.0, -0.5, 0.0, 2.0)])
    assert achievable_speed(FRAME, g, 50.0, 0.0, W, VMAX) == pytest.approx(min(8.0 + 1.0 / 4, 2.0 + 25.0 / 4))
