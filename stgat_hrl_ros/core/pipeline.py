"""The five stages of GAT-HRL and the one place they are chained.

    perception  Observation             -> Graph              (eq. 1, sensor rig, T_h history)
    prediction  Graph                   -> Prediction         (cv | ctrv | ST-GAT: eqs. 2-4, c_t)
    planner     t, ego, c_t             -> PlannedTrajectory  (rule-based Frenet | SAC, eqs. 5, 8; the
                                           perceived Graph feeds its blocked-lane pass, if it has one)
    risk        plan, Prediction, ego   -> RiskAssessment     (III-B box overlap, 1/d penalty)
    controller  t, ego, plan, c_t, risk -> command (4,)       (Stanley/PI | WCSAC, eqs. 6, 9)

Each ROS stage node wraps exactly one of these objects (decode -> step -> encode) and the
in-process drivers chain them here, in the same order, once per frame: that is why the node graph
in synchronous mode reproduces the in-process episodes seed for seed. The training environments
(training.envs) chain the same stages through a Pipeline's sense / contexts and call the planner,
risk and controller steps one by one where they inject a learner's action.

c_t (eq. 7) for the learned stages comes from core.prediction.context; `context=None` passes the
prediction stage's own latent (empty for cv / ctrv, which the classical stages ignore).
"""
from __future__ import annotations

from typing import NamedTuple, Optional, Tuple

import numpy as np

from .perception.features import Graph
from .planning.trajectory import PlannedTrajectory
from .prediction.context import context_vector
from .prediction.stage import Prediction
from .risk import RiskAssessment
from .types import Observation, Route


class Frame(NamedTuple):
    """Everything one frame of the pipeline produced."""
    graph: Graph
    prediction: Prediction
    plan: PlannedTrajectory
    risk: RiskAssessment
    command: np.ndarray


class Pipeline:
    """perception -> prediction -> planner -> risk -> controller.

    planner_context / controller_context: the c_t kind each learned stage reads ("stgat", "mlp",
    "none"), None = the prediction's latent. risk_prediction: a second prediction stage whose boxes
    the risk stage checks instead (e.g. constant velocity while c_t comes from ST-GAT)."""

    def __init__(self, perception, prediction, planner, risk, controller, planner_context: Optional[str] = None,
                 controller_context: Optional[str] = None, risk_prediction=None):
        self.perception, self.prediction, self.planner = perception, prediction, planner
        self.risk, self.controller, self.risk_prediction = risk, controller, risk_prediction
        self.planner_context, self.controller_context = planner_context, controller_context

    def reset(self, route: Route, seed: Optional[int] = None) -> None:
        """seed: the episode's, for the perception stage's sensing stresses."""
        self.perception.reset(seed)
        self.prediction.reset()
        if self.risk_prediction is not None:
            self.risk_prediction.reset()
        self.planner.reset(route)
        self.risk.reset(route)
        self.controller.reset(route)

    def context_of(self, kind: Optional[str], graph: Graph, pred: Prediction) -> np.ndarray:
        return pred.latent if kind is None else context_vector(kind, graph, pred)

    def sense(self, obs: Observation) -> Tuple[Graph, Prediction]:
        """Perception and prediction of one frame."""
        graph = self.perception.step(obs)
        return graph, self.prediction.step(graph)

    def controller_context_of(self, c_p: np.ndarray, graph: Graph, pred: Prediction) -> np.ndarray:
        """The controller's c_t: the planner's c_p when both read the same kind."""
        if self.controller_context == self.planner_context:
            return c_p
        return self.context_of(self.controller_context, graph, pred)

    def contexts(self, graph: Graph, pred: Prediction) -> Tuple[np.ndarray, np.ndarray]:
        """(c_t of the planner, c_t of the controller) of one frame."""
        c_p = self.context_of(self.planner_context, graph, pred)
        return c_p, self.controller_context_of(c_p, graph, pred)

    def step(self, obs: Observation) -> Frame:
        graph, pred = self.sense(obs)
        c_p = self.context_of(self.planner_context, graph, pred)
        plan = self.planner.step(obs.t, obs.ego, c_p, graph=graph)
        boxes = pred if self.risk_prediction is None else self.risk_prediction.step(graph)
        risk = self.risk.step(plan, boxes, obs.ego, graph)
        c_c = self.controller_context_of(c_p, graph, pred)
        return Frame(graph, pred, plan, risk, self.controller.step(obs.t, obs.ego, plan, c_c, risk))
