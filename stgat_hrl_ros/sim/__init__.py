"""highway-env scenarios standing in for CARLA: roundabout and five-way intersection.

    from stgat_hrl_ros.sim import make_env, SCENARIOS, DEFAULT_VEHICLES
"""
from .env import DEFAULT_TIME_LIMIT_S, DEFAULT_VEHICLES, SCENARIOS, ScenarioEnv, make_env

__all__ = ["make_env", "SCENARIOS", "DEFAULT_VEHICLES", "DEFAULT_TIME_LIMIT_S", "ScenarioEnv"]
