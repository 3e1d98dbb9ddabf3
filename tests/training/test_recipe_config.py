"""Training configs: `common` under a named config, and `extends:` chaining one config onto another."""
import pytest
import yaml

from stgat_hrl_ros.training.config import load_config


def _write(tmp_path, configs):
    p = tmp_path / "hrl_training.yaml"
    p.write_text(yaml.safe_dump({"common": {"seed": 0, "bc_weight": 0.5, "sac": {"hidden": [128], "tau": 0.005}},
                                 "configs": configs}))
    return str(p)


def test_extends_merges_the_own_keys_over_the_parent_chain(tmp_path):
    path = _write(tmp_path, {
        "base": {"bc_weight": 1.0, "sac": {"hidden": [64]}, "demo_steps": 10},
        "mid": {"extends": "base", "demo_steps": 20, "sac": {"tau": 0.01}},
        "leaf": {"extends": "mid", "state": "nodist"}})
    cfg = load_config("leaf", path=path)
    assert cfg["name"] == "leaf" and "extends" not in cfg
    assert cfg["state"] == "nodist" and cfg["demo_steps"] == 20 and cfg["bc_weight"] == 1.0 and cfg["seed"] == 0
    assert cfg["sac"] == {"hidden": [64], "tau": 0.01}          # nested dicts merge key by key
    assert load_config("base", path=path)["demo_steps"] == 10    # the parent is not changed by its child


def test_a_cycle_or_an_unknown_parent_is_refused_with_the_names(tmp_path):
    path = _write(tmp_path, {"a": {"extends": "b"}, "b": {"extends": "a"}, "c": {"extends": "nope"},
                             "d": {"extends": ["a", "b"]}})
    with pytest.raises(ValueError, match="a -> b -> a"):
        load_config("a", path=path)
    with pytest.raises(ValueError, match="'c' extends unknown config 'nope'"):
        load_config("c", path=path)
    with pytest.raises(ValueError, match="extends must name one config"):
        load_config("d", path=path)
    with pytest.raises(ValueError, match="unknown training config 'zzz'"):
        load_config("zzz", path=path)


def test_shipped_recipes_resolve_to_their_parents_plus_what_they_change():
    v2, bc0 = load_config("controller_v2"), load_config("controller_v2_bc0")
    assert bc0["bc_weight_final"] == 0.0 and v2["bc_weight_final"] == 0.3
    assert {k for k in v2 if v2[k] != bc0[k]} == {"bc_weight_final", "name"}
    near = load_config("planner_v3_near")
    assert near["planner_yield_range"] == 20.0 and near["planner_terminal"]["timeout"] == 20.0
    sur = load_config("controller_v2_bc0_surround")     # the surround pair's controller: the shipped recipe, 360 deg rig
    assert sur["sensor"] == "surround" and {k for k in bc0 if bc0[k] != sur[k]} == {"sensor", "name"}
