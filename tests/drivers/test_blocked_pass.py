"""The blocked-lane pass in the drivers: on by default with every sensor rig, absent from the pure
learned and the mapless stacks; a stalled car on the entry arm is passed instead of waited behind
to the time limit, with the front camera as with the surround rig."""
import pytest

from stgat_hrl_ros.drivers.registry import make_driver
from stgat_hrl_ros.evaluation.runner import EpisodeSpec, build_driver, drive_episode
from stgat_hrl_ros.sim import make_env


def test_the_pass_is_on_by_default_and_only_for_the_map_aware_stacks():
    for sensor in ("front", "surround"):
        assert make_driver("classical", sensor=sensor).planner.passer is not None
        assert make_driver("gat-hrl", sensor=sensor).planner.passer is not None
        assert make_driver("hrl-mlp", sensor=sensor).planner.passer is not None
        assert make_driver("classical", sensor=sensor, pass_blocked=False).planner.passer is None
    assert make_driver("gat-hrl-noaeb", sensor="surround").planner.passer is None
    assert make_driver("gat-hrl-mapless", sensor="surround").planner.passer is None
    for policy in ("gat-hrl-noaeb", "gat-hrl-mapless", "idm"):
        with pytest.raises(ValueError, match="pass_blocked"):
            make_driver(policy, pass_blocked=True)


def test_a_stalled_car_ahead_is_passed_not_waited_behind_to_the_limit():
    env = make_env("roundabout", time_limit_s=60.0, stress={"stalled": 1.0})
    out = {}
    for sensor in ("front", "surround"):
        for on in (True, False):
            spec = EpisodeSpec("roundabout", "classical", 50000, sensor=sensor, options=(("pass_blocked", on),))
            out[sensor, on] = drive_episode(env, build_driver(spec), spec.seed)
    env.close()
    for sensor in ("front", "surround"):
        assert out[sensor, False]["outcome"] == "timeout" and out[sensor, False]["stress"]["stalled"] == "deadlock"
        assert out[sensor, True]["outcome"] == "success" and out[sensor, True]["stress"]["stalled"] in ("passed", "waited")
