"""The `classical` policy: the five classical stages chained in-process, as the node graph runs them."""
from __future__ import annotations

from typing import Optional

import numpy as np

from ..core.control.tracker import ControllerStage
from ..core.perception.sensor import FRONT_FOV_DEG, TRACK_MEMORY_S
from ..core.perception.stage import PerceptionStage
from ..core.perception.stress import SensingStress
from ..core.pipeline import Pipeline
from ..core.planning.blocked import BlockedLanePass
from ..core.planning.rule import PlannerStage
from ..core.prediction.stage import PredictionStage
from ..core.risk import RiskStage
from ..core.types import Observation, Route


class ClassicalStack(Pipeline):
    """The `classical` policy: the five classical stages chained in-process (core.pipeline), exactly
    as the node graph runs them."""

    name = "classical"

    def __init__(self, scenario: str = "roundabout", sensor: str = "front", prediction: str = "cv",
                 planner_period: int = 5, memory_s: float = TRACK_MEMORY_S, fov_deg: float = FRONT_FOV_DEG,
                 sensing: Optional[SensingStress] = None, pass_blocked: bool = False):
        planner = PlannerStage("rule", period=planner_period)
        planner.passer = BlockedLanePass() if pass_blocked else None
        super().__init__(PerceptionStage(sensor=sensor, memory_s=memory_s, fov_deg=fov_deg, sensing=sensing),
                         PredictionStage(prediction), planner, RiskStage(), ControllerStage("stanley"))

    def reset(self, route: Route, seed: int = 0) -> None:
        super().reset(route, seed)

    def act(self, obs: Observation) -> np.ndarray:
        return self.step(obs).command
