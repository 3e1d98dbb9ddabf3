"""Reward terms of eqs. 11-12: values, signs, the anti-weaving speed reward, and the YAML weights."""
import dataclasses
import math
from pathlib import Path

import pytest

from stgat_hrl_ros.core.rl import rewards as R
from stgat_hrl_ros.core.rl.rewards import (
    ControlRewardInputs,
    ControlRewardWeights,
    PathRewardInputs,
    PathRewardWeights,
    RewardWeights,
    control_reward,
    path_reward,
)

PARAMS = Path(__file__).resolve().parents[3] / "params" / "rewards.yaml"


def test_term_names_match_the_paper_and_total_is_the_sum():
    p = path_reward(PathRewardInputs(speed=8.0, tracking_error=0.4), PathRewardWeights())
    assert list(p) == ["r_lane1", "r_lane2", "r_lane3", "r_lane4", "r_dis", "total"]
    assert p["total"] == pytest.approx(sum(v for k, v in p.items() if k != "total"))
    c = control_reward(ControlRewardInputs(speed=9.0, lateral_error=0.3, steer=0.2), ControlRewardWeights())
    assert list(c) == ["r_suc", "r_v", "r_steer", "r_yaw", "r_lat1", "r_lat2", "r_lat3", "total"]
    assert c["total"] == pytest.approx(sum(v for k, v in c.items() if k != "total"))


def test_path_terms_values():
    w = PathRewardWeights()
    # r_lane1: 0.5 * 8/10 while keeping the lane; 0 on a lane change
    assert R.r_lane1(PathRewardInputs(speed=8.0), w) == pytest.approx(0.4)
    assert R.r_lane1(PathRewardInputs(speed=30.0), w) == pytest.approx(0.5)  # capped at v_ref
    assert R.r_lane1(PathRewardInputs(speed=8.0, lane_changed=True), w) == 0.0
    # r_lane2: necessary (gains >= 2 m/s) vs unnecessary lane change
    assert R.r_lane2(PathRewardInputs(lane_changed=True, speed_gain=3.0), w) == 1.0
    assert R.r_lane2(PathRewardInputs(lane_changed=True, speed_gain=0.5), w) == -1.0
    assert R.r_lane2(PathRewardInputs(lane_changed=False, speed_gain=5.0), w) == 0.0
    # r_lane3: massive penalty for an unsafe plan, plus route deviation beyond 1 m
    assert R.r_lane3(PathRewardInputs(plan_collides=True), w) == -20.0
    assert R.r_lane3(PathRewardInputs(plan_infeasible=True, route_deviation=-3.0), w) == pytest.approx(-22.0)
    assert R.r_lane3(PathRewardInputs(route_deviation=0.5), w) == 0.0
    # r_lane4: change 1 s after the previous one (interval 3 s) -> -2/3
    assert R.r_lane4(PathRewardInputs(lane_changed=True, time_since_lane_change=1.0), w) == pytest.approx(-2 / 3)
    assert R.r_lane4(PathRewardInputs(lane_changed=True, time_since_lane_change=10.0), w) == 0.0
    assert R.r_lane4(PathRewardInputs(lane_changed=True), w) == 0.0  # first change ever
    # r_dis: -0.5 per metre, capped at 3 m
    assert R.r_dis(PathRewardInputs(tracking_error=-0.8), w) == pytest.approx(-0.4)
    assert R.r_dis(PathRewardInputs(tracking_error=50.0), w) == pytest.approx(-1.5)


def test_control_terms_values():
    w = ControlRewardWeights()
    assert R.r_suc(ControlRewardInputs(reached_plan_end=True), w) == 1.0
    # collision severity grows with impact speed: 10 * (1 + 5/10)
    assert R.r_suc(ControlRewardInputs(collision=True, impact_speed=5.0), w) == pytest.approx(-15.0)
    assert R.r_suc(ControlRewardInputs(collision=True, impact_speed=15.0), w) < R.r_suc(
        ControlRewardInputs(collision=True, impact_speed=5.0), w)
    assert R.r_suc(ControlRewardInputs(offroad=True), w) == -5.0
    # r_v: full at the reference speed, linear fall-off, floor at -w
    assert R.r_v(ControlRewardInputs(speed=10.0, speed_ref=10.0), w) == pytest.approx(0.5)
    assert R.r_v(ControlRewardInputs(speed=5.0, speed_ref=10.0), w) == pytest.approx(0.25)
    assert R.r_v(ControlRewardInputs(speed=0.0, speed_ref=10.0), w) == pytest.approx(0.0)
    assert R.r_v(ControlRewardInputs(speed=40.0, speed_ref=10.0), w) == pytest.approx(-0.5)
    assert R.r_steer(ControlRewardInputs(steer=0.5, steer_prev=0.1), w) == pytest.approx(-0.05 * 0.25 - 0.2 * 0.16)
    assert R.r_yaw(ControlRewardInputs(heading_error_pre=0.25), w) == pytest.approx(-0.2 * 0.25)
    assert R.r_lat1(ControlRewardInputs(lateral_velocity=-0.5), w) == pytest.approx(-0.05)
    assert R.r_lat2(ControlRewardInputs(lateral_error=-0.5), w) == pytest.approx(-0.15)
    # r_lat3: D went 0.30 -> 0.25 m in 0.1 s = 0.5 m/s
    assert R.r_lat3(ControlRewardInputs(lateral_error=0.25, lateral_error_prev=0.30, dt=0.1), w) == pytest.approx(-0.1)


def test_speed_reward_counts_only_the_along_lane_component():
    """Anti-weaving: the same |v| at a heading error earns less; driving backwards along the lane
    or across it earns no more than standing still."""
    w = ControlRewardWeights()
    straight = R.r_v(ControlRewardInputs(speed=10.0, speed_ref=10.0, heading_error=0.0), w)
    weaving = R.r_v(ControlRewardInputs(speed=10.0, speed_ref=10.0, heading_error=0.6), w)
    across = R.r_v(ControlRewardInputs(speed=10.0, speed_ref=10.0, heading_error=math.pi / 2), w)
    backwards = R.r_v(ControlRewardInputs(speed=10.0, speed_ref=10.0, heading_error=math.pi), w)
    standing = R.r_v(ControlRewardInputs(speed=0.0, speed_ref=10.0), w)
    assert straight > weaving > across >= backwards
    assert across == pytest.approx(standing) and backwards < standing
    # and the planner's lane-keeping reward likewise
    pw = PathRewardWeights()
    assert R.r_lane1(PathRewardInputs(speed=10.0, heading_error=0.6), pw) < R.r_lane1(PathRewardInputs(speed=10.0), pw)
    assert R.r_lane1(PathRewardInputs(speed=10.0, heading_error=math.pi), pw) == 0.0


def test_oscillating_tracking_is_penalised_more_than_steady_offset():
    w = ControlRewardWeights()
    steady = control_reward(ControlRewardInputs(speed=10.0, lateral_error=0.3, lateral_error_prev=0.3), w)
    pingpong = control_reward(ControlRewardInputs(speed=10.0, lateral_error=0.3, lateral_error_prev=-0.3,
                                                  steer=0.4, steer_prev=-0.4), w)
    assert pingpong["r_lat3"] < steady["r_lat3"] and pingpong["r_steer"] < steady["r_steer"]
    assert pingpong["total"] < steady["total"]


def test_params_file_loads_and_matches_the_defaults():
    w = RewardWeights.from_yaml(PARAMS)
    assert w == RewardWeights()  # the file documents the defaults, key for key
    assert set(w.to_dict()["path"]) == {f.name for f in dataclasses.fields(PathRewardWeights)}
    assert R.default_rewards_yaml() == str(PARAMS)


def test_yaml_overrides_and_refuses_bad_weights(tmp_path):
    f = tmp_path / "r.yaml"
    f.write_text("rewards:\n  control:\n    collision: 30\n")
    w = RewardWeights.from_yaml(f)
    assert w.control.collision == 30.0 and w.control.success == 1.0 and w.path == PathRewardWeights()
    assert R.r_suc(ControlRewardInputs(collision=True), w.control) == -30.0
    f.write_text("rewards:\n  control:\n    colision: 30\n")
    with pytest.raises(ValueError, match="colision"):
        RewardWeights.from_yaml(f)
    f.write_text("rewards:\n  path:\n    unsafe: -5\n")
    with pytest.raises(ValueError, match="rewards.path.unsafe"):
        RewardWeights.from_yaml(f)
    f.write_text("rewards:\n  speed: 1\n")
    with pytest.raises(ValueError, match="sections"):
        RewardWeights.from_yaml(f)
