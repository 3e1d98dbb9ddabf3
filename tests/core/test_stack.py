"""Pipeline stages: the rule planner replans consistently from its previous plan."""
import numpy as np
import pytest

from stgat_hrl_ros.core.stack import PlannerStage
from stgat_hrl_ros.core.types import EGO, EGO_FIELDS, Route


def ring_route():
    th = np.linspace(-np.pi / 2, np.pi, 300)               # 3/4 of a 20 m ring, CCW
    return Route(centerline=np.stack([20 * np.cos(th), 20 * np.sin(th)], 1), lane_width=4.0,
                 speed_limit=8.0, route_id=0, turn=1, entry="s", exit="w")


def ego(x, y, yaw, v):
    e = np.zeros(len(EGO_FIELDS))
    e[EGO["x"]], e[EGO["y"]], e[EGO["yaw"]], e[EGO["speed"]] = x, y, yaw, v
    e[EGO["length"]], e[EGO["width"]] = 5.0, 2.0
    return e


def test_replan_starts_from_previous_plan_not_from_the_tracking_error():
    p = PlannerStage("rule", period=1)
    p.reset(ring_route())
    first = p.step(0.0, ego(0.0, -21.0, 0.0, 6.0), np.zeros(0))   # 1 m outside the ring
    assert first.d[0] == pytest.approx(-1.0, abs=0.05)
    # half a second later the ego has drifted to 0.9 m out while the plan says ~0.98 m
    d_prev = float(np.interp(0.5, first.times, first.d))
    th = 3.0 / 20.0
    second = p.step(0.5, ego(20.9 * np.sin(th), -20.9 * np.cos(th), th, 6.0), np.zeros(0))
    assert second.d[0] == pytest.approx(d_prev, abs=1e-9)
    assert abs(second.d[0] - (-0.9)) > 0.05     # not re-anchored on the measured offset


def test_far_from_previous_plan_replans_from_the_measurement():
    p = PlannerStage("rule", period=1)
    p.reset(ring_route())
    p.step(0.0, ego(0.0, -20.0, 0.0, 6.0), np.zeros(0))
    th = 3.0 / 20.0
    plan = p.step(0.5, ego(23.0 * np.sin(th), -23.0 * np.cos(th), th, 6.0), np.zeros(0))  # 3 m out
    assert plan.d[0] == pytest.approx(-3.0, abs=0.05)
