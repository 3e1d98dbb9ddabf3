"""Pipeline stages: the rule planner replans consistently from its previous plan; the risk stage's AEB view."""
import numpy as np
import pytest

from stgat_hrl_ros.core.planning.rule import PlannerStage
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


# ------------------------------------------------------------------ AEB view of the risk stage
def test_motion_poses_follow_the_current_speed_yaw_rate_and_acceleration():
    from stgat_hrl_ros.core.risk import motion_poses

    e = ego(0.0, 0.0, 0.0, 5.0)
    m = motion_poses(e, 10, dt=0.1, a_min=0.0)             # straight, 5 m/s, 1 s
    assert m[-1, 0] == pytest.approx(5.0, abs=1e-9) and m[-1, 1] == pytest.approx(0.0, abs=1e-9)
    e[EGO["ax"]] = 2.0                                     # + 0.5 a t^2 = 1 m
    assert motion_poses(e, 10)[-1, 0] == pytest.approx(6.0, abs=0.02)
    e[EGO["ax"]], e[EGO["yaw_rate"]] = 0.0, 0.5            # circle of radius 10 m
    m = motion_poses(e, 10, a_min=0.0)
    assert m[-1, 2] == pytest.approx(0.5, abs=1e-6)
    assert m[-1, 0] == pytest.approx(10 * np.sin(0.5), abs=0.02)
    assert m[-1, 1] == pytest.approx(10 * (1 - np.cos(0.5)), abs=0.02)


def test_motion_poses_assume_a_launch_at_rest():
    """At rest with no acceleration the car would 'go nowhere' and the AEB would let every next
    throttle pass (the stop-go creep into a queued car): A_LAUNCH is assumed instead."""
    from stgat_hrl_ros.core.risk import A_LAUNCH, motion_poses

    e = ego(0.0, 0.0, 0.0, 0.0)
    assert motion_poses(e, 10)[-1, 0] == pytest.approx(0.5 * A_LAUNCH, abs=0.01)    # 0.5 a t^2 at 1 s
    assert motion_poses(e, 10, a_min=0.0)[-1, 0] == 0.0
    e[EGO["ax"]] = 3.0                                     # a measured launch is stronger: kept
    assert motion_poses(e, 10)[-1, 0] == pytest.approx(1.5, abs=0.02)


def test_aeb_conflict_at_rest_behind_a_queued_car_close_ahead():
    from stgat_hrl_ros.core.risk import aeb_conflict_time

    e = ego(0.0, 0.0, 0.0, 0.0)
    assert aeb_conflict_time(e, _stopped_leader(0.3)) < 1.0      # throttle now would touch it within 1 s
    assert 1.0 < aeb_conflict_time(e, _stopped_leader(3.0)) < 3.0   # 0.5 A_LAUNCH t^2 reaches it later


def _stopped_leader(gap_m: float, T_h: int = 10):
    """A Graph with the ego at the origin (heading +x) and one car standing gap_m ahead (bumpers)."""
    from stgat_hrl_ros.core.perception.features import FEAT, Graph

    feats = np.zeros((T_h, 2, 10))
    feats[:, 1, FEAT["x"]] = 5.0 + gap_m
    mask = np.ones((T_h, 2), bool)
    return Graph(t=1.0, feats=feats, mask=mask, ids=np.array([-1, 7]), sizes=np.array([[5.0, 2.0], [5.0, 2.0]]))


def test_motion_conflict_sees_a_stopped_leader_that_a_slow_plan_and_a_departing_prediction_miss():
    """The case behind the AEB: the plan barely moves (replanned from standstill), the learned
    prediction expects the queued car to pull away, but the ego is already rolling at 1.5 m/s."""
    from stgat_hrl_ros.core.planning.trajectory import PlannedTrajectory
    from stgat_hrl_ros.core.prediction.stage import Prediction
    from stgat_hrl_ros.core.risk import RiskStage

    times = np.arange(31) * 0.1
    slow = PlannedTrajectory(t0=1.0, times=times, xy=np.stack([0.05 * times ** 2, 0 * times], 1),
                             yaw=np.zeros(31), v=0.1 * times)
    away = np.zeros((1, 30, 3))
    away[0, :, 0] = 5.6 + 2.0 * (0.1 * np.arange(1, 31)) ** 2     # "it pulls away"
    pred = Prediction(t=1.0, ids=np.array([7]), traj=away, sizes=np.array([[5.0, 2.0]]))
    e = ego(0.0, 0.0, 0.0, 1.5)
    stage = RiskStage(motion_check=True)
    assert RiskStage().step(slow, pred, e, _stopped_leader(0.6)).motion_conflict_time == float("inf")  # off
    r = stage.step(slow, pred, e, _stopped_leader(0.6))
    assert not r.conflict                                  # the paper's plan-based check: nothing
    assert 0.0 < r.motion_conflict_time <= 0.5             # 0.6 m at 1.5 m/s, against the CV box
    assert stage.step(slow, pred, e).motion_conflict_time == float("inf")   # without the graph: missed
    at_rest = stage.step(slow, pred, ego(0.0, 0.0, 0.0, 0.0), _stopped_leader(0.6)).motion_conflict_time
    assert r.motion_conflict_time < at_rest < 1.5          # at rest: only the assumed launch (A_LAUNCH)


def test_aeb_override_brakes_stop_short_and_keeps_the_steering():
    from stgat_hrl_ros.core.control.shield import aeb_override
    from stgat_hrl_ros.core.types import CMD

    cmd = np.array([0.3, 0.8, 0.0, 1.0])
    assert not aeb_override(cmd.copy(), 5.0, 1.5, aeb_time=1.0, margin=1.0)     # conflict too far: no action
    assert not aeb_override(cmd.copy(), 5.0, 0.2, aeb_time=0.0, margin=1.0)     # off
    c = cmd.copy()
    assert aeb_override(c, 1.5, 0.4, aeb_time=1.0, margin=1.0)
    assert c[CMD["steer"]] == 0.3 and c[CMD["turn_signal"]] == 1.0
    assert c[CMD["throttle"]] == 0.0 and c[CMD["brake"]] == 1.0                 # 0.6 m - 1 m margin: full brake
    c = cmd.copy()
    assert aeb_override(c, 10.0, 0.9, aeb_time=1.0, margin=1.0)                 # 9 m - 1 m: v^2 / 2d = 6.25 m/s^2
    from stgat_hrl_ros.core.types import MAX_BRAKE
    assert c[CMD["brake"]] == pytest.approx(min(1.0, 6.25 / MAX_BRAKE))
