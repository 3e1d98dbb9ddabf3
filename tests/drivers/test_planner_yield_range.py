"""The SAC planner's yield-zone distance scale (SACPlannerParams.yield_range): a training config
sets it (`planner_yield_range`), the planner's weights record it, and load_sac_planner (the
in-process stack's and planner_node's loader) drives with the range the planner was trained on."""
import pytest

from stgat_hrl_ros.core.planning.sac_planner import SACPlannerParams, yield_features
from stgat_hrl_ros.core.weights import read_weights, save_policy
from stgat_hrl_ros.drivers.learned import load_sac_planner, resolve_hrl
from stgat_hrl_ros.drivers.registry import make_driver
from stgat_hrl_ros.training.config import load_config
from stgat_hrl_ros.training.loop import make_stage_env, planner_yield_range


def _planner_with_range(tmp_path, yield_range):
    src = resolve_hrl("roundabout", "stgat").planner_weights
    wf = read_weights(src, "policy", check_manifest=False)
    path = tmp_path / "hrl_planner_stgat_both.pt"
    save_policy(path, wf.state["actor"], wf.config["obs_dim"], wf.config["act_dim"], wf.config["hidden"],
                {**wf.meta, "yield_range": yield_range})
    return path


def test_the_range_scales_the_zone_distance_input():
    zones = [(65.5, 73.5)]
    assert yield_features(zones, 35.0, 20.0) == (1.0, 0.0)             # 30.5 m away: beyond 20 m
    assert yield_features(zones, 35.0, 50.0) == (pytest.approx(0.61), 0.0)
    assert yield_features(zones, 70.0, 20.0) == (0.0, 1.0)


def test_a_planner_drives_with_the_range_its_file_records(tmp_path):
    assert load_sac_planner("roundabout", "stgat").p.yield_range == SACPlannerParams.yield_range   # no key: 50 m
    path = _planner_with_range(tmp_path, 20.0)
    assert load_sac_planner("roundabout", "stgat", weights=path).p.yield_range == 20.0
    stack = make_driver("gat-hrl", scenario="roundabout", planner_weights=str(path))
    assert stack.planner.p.yield_range == 20.0


def test_training_uses_the_configured_range():
    env = make_stage_env("planner", load_config("smoke", overrides={"planner_yield_range": 20.0}), ("roundabout",))
    try:
        assert env.planner.p.yield_range == 20.0
    finally:
        env.close()
    assert planner_yield_range(load_config("planner_v3")) == 50.0
    assert planner_yield_range(load_config("planner_v3_near")) == 20.0
    with pytest.raises(ValueError, match="planner_yield_range"):
        planner_yield_range({"planner_yield_range": 0.0})
