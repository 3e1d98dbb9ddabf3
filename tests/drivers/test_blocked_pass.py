"""The blocked-lane pass in the drivers: on by default where the sensor rig sees the lane behind
(surround), off with the front camera, absent from the pure learned and the mapless stacks; a
stalled car on the entry arm is passed instead of waited behind to the time limit."""
import pytest

from stgat_hrl_ros.drivers.registry import make_driver
from stgat_hrl_ros.evaluation.runner import EpisodeSpec, build_driver, drive_episode
from stgat_hrl_ros.sim import make_env


def test_the_pass_is_on_where_the_rig_sees_behind_and_only_for_the_map_aware_stacks():
    assert make_driver("classical", sensor="front").planner.passer is None
    assert make_driver("classical", sensor="surround").planner.passer is not None
    assert make_driver("classical", sensor="front", fov_deg=360.0).planner.passer is not None
    assert make_driver("classical", sensor="front", pass_blocked=True).planner.passer is not None
    assert make_driver("classical", sensor="surround", pass_blocked=False).planner.passer is None
    assert make_driver("gat-hrl", sensor="surround").planner.passer is not None
    assert make_driver("gat-hrl-noaeb", sensor="surround").planner.passer is None
    assert make_driver("gat-hrl-mapless", sensor="surround").planner.passer is None
    for policy in ("gat-hrl-noaeb", "gat-hrl-mapless", "idm"):
        with pytest.raises(ValueError, match="pass_blocked"):
            make_driver(policy, pass_blocked=True)


def test_a_stalled_car_ahead_is_passed_not_waited_behind_to_the_limit():
    env = make_env("roundabout", time_limit_s=60.0, stress={"stalled": 1.0})
    out = {}
    for on in (True, False):
        spec = EpisodeSpec("roundabout", "classical", 50000, sensor="surround", options=(("pass_blocked", on),))
        drv = build_driver(spec)
        out[on] = drive_episode(env, drv, spec.seed)
    env.close()
    assert out[False]["outcome"] == "timeout" and out[False]["stress"]["stalled"] == "deadlock"
    assert out[True]["outcome"] == "success" and out[True]["stress"]["stalled"] in ("passed", "waited")
