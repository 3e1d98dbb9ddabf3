"""The flat-sac ablation's observation (core/flat.py): one FlatObserver for the training env and
the driver."""
import numpy as np

from stgat_hrl_ros.core.flat import FLAT_FIELDS, FLAT_OBS_DIM, FlatObserver
from stgat_hrl_ros.core.perception.stage import PerceptionStage
from stgat_hrl_ros.core.planning.rule import PlannerStage
from stgat_hrl_ros.core.types import EGO
from stgat_hrl_ros.drivers.registry import make_driver
from stgat_hrl_ros.sim import make_env

SC_RING, SC_FIVE = FLAT_FIELDS.index("scenario_roundabout"), FLAT_FIELDS.index("scenario_fiveway")
PROGRESS, V_CURVE = FLAT_FIELDS.index("progress"), FLAT_FIELDS.index("v_curve")


def test_the_observer_follows_the_route_and_reads_the_curve_speed_of_the_rule_planner():
    """Along an episode: progress (s / route length) never runs back, v_curve is the rule planner's
    curve-limited speed at the ego's arc length, and the observation has FLAT_OBS_DIM entries."""
    env = make_env("roundabout", vehicles=6)
    obs, info = env.reset(seed=50003)
    route = info["route"]
    flat, perception = FlatObserver("roundabout"), PerceptionStage()
    flat.reset(route)
    rule = PlannerStage("rule", period=1)
    rule.reset(route)
    driver = make_driver("classical", scenario="roundabout")
    driver.reset(route, 50003)
    progress = []
    for _ in range(300):
        o, v_curve = flat(obs.ego, perception.step(obs))
        assert o.shape == (FLAT_OBS_DIM,) and o.dtype == np.float32
        s = flat.follow.s(obs.ego[[EGO["x"], EGO["y"]]])
        assert v_curve == rule.target_speed(s)
        progress.append(float(o[PROGRESS]))
        obs, _, done, trunc, _ = env.step(driver.act(obs))
        if done or trunc:
            break
    assert len(progress) > 100 and np.all(np.diff(progress) > -1e-6) and progress[-1] > progress[0]


def test_the_scenario_given_at_reset_is_the_one_the_observation_names():
    """The training env alternates scenarios on one observer: each reset's scenario is the one-hot."""
    flat, perception = FlatObserver("roundabout"), PerceptionStage()
    for sc in ("fiveway", "roundabout", "fiveway"):
        obs, info = make_env(sc, vehicles=4).reset(seed=50004)
        flat.reset(info["route"], sc)
        o, _ = flat(obs.ego, perception.step(obs))
        assert (o[SC_RING], o[SC_FIVE]) == ((0.0, 1.0) if sc == "fiveway" else (1.0, 0.0))
    flat.reset(info["route"])                  # no scenario given: the last one stays
    assert flat(obs.ego, perception.step(obs))[0][SC_FIVE] == 1.0


def test_the_training_env_and_the_driver_see_the_same_first_observation():
    """FlatEnv (training) and FlatSacDriver (evaluation) observe the same frame alike."""
    from stgat_hrl_ros.drivers.learned import FlatSacDriver
    from stgat_hrl_ros.training.envs import FlatEnv

    train_obs, _ = FlatEnv(scenarios=("fiveway",)).reset(seed=50005)
    obs, info = make_env("fiveway").reset(seed=50005)
    drv = FlatSacDriver(scenario="fiveway")
    drv.reset(info["route"], 50005)
    assert np.array_equal(drv.observe(obs), train_obs)
