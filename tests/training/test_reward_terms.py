"""training/reward_terms.py: the planner's additions to eq. 11 (the terminal term, the time cost) and
the recipes' weight overrides of eq. 12."""
import numpy as np
import pytest

from stgat_hrl_ros.training import reward_terms as R
from stgat_hrl_ros.training.config import load_config

TERMINAL = {"success": 10.0, "collision": 20.0, "timeout": 20.0}


def _reward(**kw):
    base = dict(outcome=None, lane_changed=False, kept_lane=True, speed=5.0, heading_error=0.0, speed_gain=0.0,
                plan_collides=False, plan_infeasible=False, route_deviation=0.0, time_since_lane_change=9.0,
                tracking_error=0.0)
    return R.planner_reward(TERMINAL, **{**base, **kw})


def test_the_time_cost_is_charged_per_second_the_decision_lasted():
    free, terms0 = _reward(elapsed_s=0.5)
    paid, terms = _reward(elapsed_s=0.5, time_cost=0.2)
    assert terms0["r_time"] == 0.0
    assert terms["r_time"] == pytest.approx(-0.1)
    assert paid == pytest.approx(free - 0.1)
    short, _ = _reward(elapsed_s=0.2, time_cost=0.2)      # a decision cut short by the episode's end
    assert short == pytest.approx(free - 0.04)


def test_with_the_time_cost_a_quicker_route_earns_more():
    """r_lane1 pays per metre: 50 m at 3 m/s and at 6.7 m/s earn the same without the cost."""
    def route(v, cost):
        n = round(50.0 / v / 0.5)
        return n * _reward(speed=v, elapsed_s=0.5, time_cost=cost)[0]
    assert route(3.0, 0.0) == pytest.approx(route(6.7, 0.0), rel=0.1)
    assert route(6.7, 0.2) > route(3.0, 0.2) + 1.0


def test_a_negative_time_cost_is_refused():
    with pytest.raises(ValueError, match="planner_time_cost"):
        _reward(elapsed_s=0.5, time_cost=-0.1)


def test_the_recipes_name_their_time_cost():
    assert load_config("planner_v3")["planner_time_cost"] == 0.0      # eq. 11 as written
    assert load_config("planner_v3_time")["planner_time_cost"] == 0.2


def test_the_planner_env_charges_the_configured_cost():
    from stgat_hrl_ros.training.loop import make_stage_env

    cfg = load_config("smoke", overrides={"planner_time_cost": 0.3})
    env = make_stage_env("planner", cfg, ("roundabout",))
    try:
        obs, _ = env.reset(seed=1000)
        _, _, _, _, info = env.step(np.zeros(2))
        assert info["frames"] > 0
        assert info["terms"]["r_time"] == pytest.approx(-0.3 * 0.1 * info["frames"])
    finally:
        env.close()


def _control(**kw):
    base = dict(outcome=None, v=6.0, v_ref=7.0, heading_error=0.0, heading_error_pre=0.0, steer=0.0,
                steer_prev=0.0, lateral_velocity=0.0, D=0.0, D_prev=0.0, plan_end=False)
    return R.controller_reward(**{**base, **kw})


def test_control_reward_overrides_reweight_eq12_terms():
    w = R.control_weights(load_config("controller_v2_bc0_track")["control_reward_overrides"])
    assert w.speed == 1.5 and w.collision == R.weights().control.collision     # only what the recipe names
    _, base = _control()
    _, track = _control(control_w=w)
    assert track["r_v"] == pytest.approx(3.0 * base["r_v"])
    assert {k: v for k, v in track.items() if k != "r_v"} == {k: v for k, v in base.items() if k != "r_v"}
    assert R.control_weights(None) is R.weights().control
    with pytest.raises(ValueError, match="bogus"):
        R.control_weights({"bogus": 1.0})


@pytest.mark.parametrize("stage", ["controller", "flat"])
def test_the_eq12_envs_train_on_the_recipes_weights(stage):
    from stgat_hrl_ros.training.loop import make_stage_env

    cfg = load_config("controller_v2_bc0_track", overrides={"context": "none", "prediction": "cv"})
    env = make_stage_env(stage, cfg, ("roundabout",))
    try:
        assert env.control_w.speed == 1.5
    finally:
        env.close()
