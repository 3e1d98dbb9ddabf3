"""PredictionStage: Graph -> Prediction (cv | ctrv | ST-GAT trajectories and the latent c_t)."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..perception.features import Graph
from ..types import DT, T_F
from . import kinematic as predictors


# ---------------------------------------------------------------------------------- prediction
@dataclass
class Prediction:
    """Predicted neighbour poses at t + dt .. t + T_f dt and the ego scene latent c_t.

    ids: (N,) object ids (the graph's rows 1..). traj: (N, T_f, 3) [x, y, yaw] map frame.
    sizes: (N, 2) [length, width] m. latent: (D,) float32 (D = 0 for cv / ctrv).
    """
    t: float
    ids: np.ndarray
    traj: np.ndarray
    sizes: np.ndarray
    latent: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))


class PredictionStage:
    """cv / ctrv kinematic baselines or the ST-GAT model, behind one interface."""

    KINDS = ("cv", "ctrv", "stgat")

    def __init__(self, kind: str = "cv", T_f: int = T_F, dt: float = DT, weights: Optional[str] = None):
        if kind not in self.KINDS:
            raise ValueError(f"prediction kind must be one of {self.KINDS}, got {kind!r}")
        self.kind, self.T_f, self.dt = kind, T_f, dt
        self.model = None
        if kind == "stgat":
            from .stgat import load_default_predictor

            self.model = load_default_predictor(weights)

    def reset(self) -> None:
        pass

    def step(self, graph: Graph) -> Prediction:
        if self.kind == "stgat":
            traj, latent = self.model.predict_graph(graph, T_f=self.T_f)
        else:
            traj = predictors.PREDICTORS[self.kind](graph.feats, graph.mask, T_f=self.T_f, dt=self.dt)[1:]
            latent = np.zeros(0, np.float32)
        return Prediction(t=graph.t, ids=graph.ids[1:].copy(), traj=np.asarray(traj, np.float64),
                          sizes=graph.sizes[1:].astype(np.float64), latent=np.asarray(latent, np.float32))
