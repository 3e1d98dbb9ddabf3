"""Outcome classification and the ego's brake."""
import math

import numpy as np
import pytest

from stgat_hrl_ros.core.types import EGO, MAX_BRAKE, OBJ
from stgat_hrl_ros.sim import SCENARIOS, make_env
from stgat_hrl_ros.sim.simple_driver import LaneKeepDriver

BRAKE = np.array([0.0, 0.0, 1.0, 0.0])


def test_stand_still_is_timeout():
    env = make_env("roundabout", vehicles=0, time_limit_s=4.0)
    env.reset(seed=0)
    for i in range(100):
        obs, _, term, trunc, info = env.step(BRAKE)
        if term or trunc:
            break
    assert info["outcome"] == "timeout" and trunc and not term
    assert info["sim_time_s"] == pytest.approx(4.0)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_follow_route_is_success(scenario):
    env = make_env(scenario, vehicles=0)
    obs, info = env.reset(seed=5)
    drv = LaneKeepDriver(cruise=8.0)
    drv.reset(info["route"], 5)
    for _ in range(1000):
        obs, _, term, trunc, info = env.step(drv.act(obs))
        if term or trunc:
            break
    assert info["outcome"] == "success" and term
    assert info["sim_time_s"] < env.time_limit_s


def test_drive_off_is_offroad():
    env = make_env("fiveway", vehicles=0)
    env.reset(seed=2)
    for _ in range(300):
        obs, _, term, trunc, info = env.step(np.array([-0.4, 0.3, 0.0, 0.0]))
        if term or trunc:
            break
    assert info["outcome"] == "offroad"


def test_drive_into_car_is_collision():
    env = make_env("roundabout", vehicles=0)
    obs, info = env.reset(seed=4)
    road = env.road
    road._append(road.ego_route, road.ego_s + 25.0, 0.0)
    road.crash_t[-1] = 0.0                      # a broken-down car: stays where it is
    drv = LaneKeepDriver(cruise=8.0, brake_for_leader=False)
    drv.reset(info["route"], 4)
    for _ in range(200):
        obs, _, term, trunc, info = env.step(drv.act(obs))
        if term or trunc:
            break
    assert info["outcome"] == "collision" and term


def test_full_brake_never_reverses():
    env = make_env("fiveway", vehicles=0)
    obs, _ = env.reset(seed=1)
    for _ in range(20):                          # accelerate
        obs, *_ = env.step(np.array([0.0, 1.0, 0.0, 0.0]))
    v0 = obs.ego[EGO["speed"]]
    assert v0 > 10.0
    speeds, xy = [v0], [obs.ego[:2].copy()]
    yaw = obs.ego[EGO["yaw"]]
    for _ in range(50):
        obs, *_ = env.step(BRAKE)
        speeds.append(obs.ego[EGO["speed"]])
        xy.append(obs.ego[:2].copy())
    speeds = np.array(speeds)
    assert np.all(speeds >= 0.0) and np.all(np.diff(speeds) <= 1e-12)
    assert speeds[-1] == 0.0
    # deceleration is MAX_BRAKE while moving
    assert speeds[0] - speeds[1] == pytest.approx(MAX_BRAKE * env.dt, abs=1e-9)
    fwd = np.diff(np.array(xy), axis=0) @ np.array([math.cos(yaw), math.sin(yaw)])
    assert np.all(fwd >= -1e-9)                  # never moves backwards
    assert np.allclose(xy[-1], xy[-5])


def test_observation_contract():
    env = make_env("roundabout")
    obs, info = env.reset(seed=9)
    for _ in range(30):
        obs, *_ = env.step(BRAKE)
    assert obs.ego.dtype == np.float64 and obs.ego.shape == (13,)
    assert obs.objects.dtype == np.float64 and obs.objects.shape[1] == 12
    ids = obs.objects[:, OBJ["id"]]
    assert np.all(np.diff(ids) > 0)              # sorted, unique
    d = np.hypot(obs.objects[:, OBJ["x"]] - obs.ego[0], obs.objects[:, OBJ["y"]] - obs.ego[1])
    assert np.all(d <= 100.0)
    assert set(np.unique(obs.objects[:, OBJ["turn_signal"]])) <= {-1.0, 0.0, 1.0}
    # velocity consistent with yaw (rails: no slip) and speed >= 0
    v = np.hypot(obs.objects[:, OBJ["vx"]], obs.objects[:, OBJ["vy"]])
    yaw_v = np.arctan2(obs.objects[:, OBJ["vy"]], obs.objects[:, OBJ["vx"]])
    moving = v > 0.5
    dy = (yaw_v - obs.objects[:, OBJ["yaw"]] + np.pi) % (2 * np.pi) - np.pi
    assert np.all(np.abs(dy[moving]) < 1e-6)


def test_rep103_heading_of_a_north_bound_start():
    env = make_env("roundabout", vehicles=0)
    for seed in range(40):
        obs, info = env.reset(seed=seed)
        if info["route"].entry == "south":
            break
    assert info["route"].entry == "south"
    # the south arm is at map y < 0 and its inbound lanes head north (+pi/2), right-hand traffic -> x > 0
    assert obs.ego[EGO["y"]] < -50.0 and obs.ego[EGO["x"]] > 0.0
    assert obs.ego[EGO["yaw"]] == pytest.approx(math.pi / 2, abs=1e-6)
    obs, *_ = env.step(np.array([0.0, 1.0, 0.0, 0.0]))
    assert obs.ego[EGO["vy"]] > 0 and obs.ego[EGO["ay"]] == pytest.approx(5.0, abs=1e-6)
    # steer > 0 is a left turn: yaw rate > 0 (CCW)
    obs, *_ = env.step(np.array([0.5, 0.0, 0.0, 1.0]))
    assert obs.ego[EGO["yaw_rate"]] > 0 and obs.ego[EGO["steer"]] > 0 and obs.ego[EGO["turn_signal"]] == 1
