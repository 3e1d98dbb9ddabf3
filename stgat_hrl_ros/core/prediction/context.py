"""The scene context c_t that eq. 7 concatenates to the planner's and the controller's states.

    context "stgat": the ST-GAT ego scene latent (PredictionStage("stgat").latent, D = 32)
    context "mlp"  : the same per-object features (eq. 1, current frame, ego frame, nearest
                     K = 6 + presence flag) flattened; the actor/critic MLP is the encoder
                     (the `hrl-mlp` ablation: no ST-GAT)
    context "none" : D = 0
`context_vector(kind, graph, prediction)` computes it, the same way in-process and in the nodes."""
from __future__ import annotations

import numpy as np

from ..perception.features import FEAT, Graph, to_ego_frame
from ..types import POS_SCALE, V_SCALE
from .stage import Prediction

CONTEXTS = ("stgat", "mlp", "none")


MLP_K = 6                    # nearest neighbours in the `mlp` context


MLP_OBJ_FEATS = 8            # per neighbour: x, y, cos yaw, sin yaw, vx, vy, p, present


def context_dim(kind: str, latent_dim: int = 32) -> int:
    if kind not in CONTEXTS:
        raise ValueError(f"context must be one of {CONTEXTS}, got {kind!r}")
    return {"stgat": latent_dim, "mlp": MLP_K * MLP_OBJ_FEATS, "none": 0}[kind]


def neighbour_features(graph: Graph, k: int = MLP_K) -> np.ndarray:
    """The current frame's eq. 1 features of the k nearest observed objects in the ego frame,
    scaled and flattened: (k * MLP_OBJ_FEATS,) float32, absent slots all zero."""
    out = np.zeros((k, MLP_OBJ_FEATS), np.float32)
    if graph.feats.shape[1] <= 1:
        return out.ravel()
    seen = graph.mask[-1, 1:]
    if not np.any(seen):
        return out.ravel()
    f = to_ego_frame(graph.feats[-1, 1:][seen].astype(np.float64), graph.ego_pose)
    order = np.argsort(np.hypot(f[:, FEAT["x"]], f[:, FEAT["y"]]))[:k]
    f = f[order]
    n = len(f)
    out[:n, 0] = f[:, FEAT["x"]] / POS_SCALE
    out[:n, 1] = f[:, FEAT["y"]] / POS_SCALE
    out[:n, 2] = np.cos(f[:, FEAT["yaw"]])
    out[:n, 3] = np.sin(f[:, FEAT["yaw"]])
    out[:n, 4] = f[:, FEAT["vx"]] / V_SCALE
    out[:n, 5] = f[:, FEAT["vy"]] / V_SCALE
    out[:n, 6] = f[:, FEAT["p"]]
    out[:n, 7] = 1.0
    return out.ravel()


def context_vector(kind: str, graph: Graph, prediction: Prediction) -> np.ndarray:
    """c_t for the given context kind (module docstring)."""
    if kind == "stgat":
        if prediction.latent.size == 0:
            raise ValueError("context 'stgat' needs PredictionStage('stgat') (its latent is empty)")
        return np.asarray(prediction.latent, np.float32)
    if kind == "mlp":
        return neighbour_features(graph)
    if kind == "none":
        return np.zeros(0, np.float32)
    raise ValueError(f"context must be one of {CONTEXTS}, got {kind!r}")


def with_context(stage: str, base: np.ndarray, latent: np.ndarray, context: str, obs_dim: int) -> np.ndarray:
    """s-bar = s (+) c_t (eq. 7) as float32, checked against the policy's obs_dim. Context "none"
    ignores whatever latent the caller has (a node may always pass /prediction/latent)."""
    lat = np.zeros(0) if context == "none" else np.asarray(latent, np.float64).ravel()
    obs = np.concatenate([base, lat]).astype(np.float32)
    if obs.shape != (obs_dim,):
        raise ValueError(f"{stage} state has {obs.shape[0]} dims, expected {obs_dim} "
                         f"(context {context!r} got a latent of {lat.size})")
    return obs
