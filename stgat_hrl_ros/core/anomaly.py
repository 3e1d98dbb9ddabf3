"""The risk-constrained response to anomalies: vehicles that do not move as predicted.

The paper's future work: "a risk-constrained module will improve the control layer's response to
anomalies". A learned predictor is trained on traffic that obeys its rules: it expects a car at a
give-way line to slow, a leader to keep its gap, a car to keep to the limit. When a car does not,
the risk module, checking the ego's plan against those predicted boxes, sees no conflict until the
car is upon the ego.

The guard scores each tracked vehicle by its prediction residual: where it is now against where the
predictor said, `horizon_frames` ago, it would be now,

    z_i = |p_i(t) - p^_i(t | t - h)| / (sigma0_m + sigma_speed_s * |v_i| )

(the scale grows with the vehicle's speed: a 1 s prediction of a fast car errs by more). A vehicle
whose z exceeds `threshold` is anomalous for `hold_s`. For an anomalous vehicle the risk module no
longer trusts the predictor alone: its constant-velocity boxes (it keeps doing what it is doing, not
what traffic rules would have it do) are checked too, inflated by `inflate_m`. The checked set is a
superset of the predictor's, so the response can only add risk, and only where a vehicle
misbehaves: in traffic that moves as predicted it changes nothing. The controller sees the higher
risk and time to conflict in its state (eq. 6's risk inputs), the AEB the earlier conflict.

Calibrated, not trained: sigma0 / sigma_speed and the threshold from the residuals of the shipped
ST-GAT in plain and in stressed traffic on training seeds (`stgat-hrl anomaly-calibrate`,
evaluation/anomaly_calibration.py; results/anomaly/). What that shows: hard braking stands out
(z p99 4.5 against 1.2-1.4), speeders and violators do not (their z is distributed as in plain
traffic, where 0.2-0.35 % of the samples exceed 3: ST-GAT's own errors at junction decisions are as
large as theirs), so the guard acts on hard brakers and, now and then, on ordinary traffic.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Deque, Dict, Optional, Tuple

import numpy as np

from .perception.features import FEAT, Graph
from .prediction import kinematic as predictors
from .prediction.stage import Prediction
from .types import DT, T_F


@dataclass(frozen=True)
class AnomalyParams:
    horizon_frames: int = 10      # [frames] residual of the prediction made this long ago (1 s at 10 Hz)
    sigma0_m: float = 0.5         # [m] residual scale at rest
    sigma_speed_s: float = 0.1    # [s] residual scale per m/s of the vehicle's speed
    threshold: float = 3.0        # z above which a vehicle is anomalous (inf: scores only)
    hold_s: float = 3.0           # [s] anomalous for this long after its last residual above threshold
    inflate_m: float = 0.5        # [m] added to the length and width of an anomalous vehicle's boxes

    def __post_init__(self):
        if int(self.horizon_frames) < 1 or int(self.horizon_frames) > T_F:
            raise ValueError(f"horizon_frames must be in [1, {T_F}], got {self.horizon_frames}")
        if not (np.isfinite(self.sigma0_m) and self.sigma0_m > 0):
            raise ValueError(f"sigma0_m must be > 0, got {self.sigma0_m}")
        if not self.threshold > 0:
            raise ValueError(f"threshold must be > 0 (inf: score, never act), got {self.threshold}")
        for name in ("sigma_speed_s", "hold_s", "inflate_m"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be >= 0, got {v}")


class AnomalyGuard:
    """Per-frame: prediction residuals -> anomalous vehicles -> the boxes the risk module checks."""

    def __init__(self, params: AnomalyParams = AnomalyParams(), T_f: int = T_F, dt: float = DT):
        self.p, self.T_f, self.dt = params, int(T_f), float(dt)
        self.reset()

    def reset(self) -> None:
        h = int(self.p.horizon_frames)
        # (t, {id: predicted (x, y) at t + h dt}) of the last h frames
        self._past: Deque[Tuple[float, Dict[int, np.ndarray]]] = deque(maxlen=h)
        self.flagged: Dict[int, float] = {}     # id -> time of its last residual above threshold
        self.scores: Dict[int, float] = {}      # id -> z of this frame (vehicles with a due prediction)
        self.residuals: Dict[int, Tuple[float, float]] = {}   # id -> (residual [m], speed [m/s]) of this frame

    @property
    def score(self) -> float:
        """The frame's largest z (0 when no prediction fell due)."""
        return max(self.scores.values(), default=0.0)

    def active(self, t: float) -> Tuple[int, ...]:
        return tuple(sorted(i for i, t_last in self.flagged.items() if t - t_last <= self.p.hold_s + 1e-9))

    def _residuals(self, graph: Graph) -> None:
        self.scores, self.residuals = {}, {}
        if len(self._past) < self._past.maxlen:
            return
        t_due, due = self._past[0]
        if abs((t_due + self.p.horizon_frames * self.dt) - graph.t) > 0.5 * self.dt:
            return       # a gap in the frames: no prediction falls due exactly now
        now = graph.feats[-1]
        seen = graph.mask[-1]
        for row in range(1, len(graph.ids)):
            vid = int(graph.ids[row])
            if not seen[row] or vid not in due:
                continue
            err = float(np.hypot(*(now[row, [FEAT["x"], FEAT["y"]]] - due[vid])))
            speed = float(np.hypot(now[row, FEAT["vx"]], now[row, FEAT["vy"]]))
            z = err / (self.p.sigma0_m + self.p.sigma_speed_s * speed)
            self.scores[vid], self.residuals[vid] = z, (err, speed)
            if z > self.p.threshold:
                self.flagged[vid] = graph.t

    def step(self, graph: Optional[Graph], pred: Prediction) -> Prediction:
        """The prediction the risk module checks this frame: `pred`, plus the inflated
        constant-velocity boxes of the anomalous vehicles still in the graph."""
        if graph is None:
            raise ValueError("the anomaly guard needs the perceived graph (the vehicles' observed positions)")
        self._residuals(graph)
        h = int(self.p.horizon_frames)
        if pred.traj.shape[1] >= h:
            self._past.append((float(pred.t), {int(i): np.asarray(tr[h - 1, :2], np.float64)
                                               for i, tr in zip(pred.ids, pred.traj)}))
        active = self.active(float(graph.t))
        self.flagged = {i: self.flagged[i] for i in active}      # the ones held no longer are forgotten
        rows = [r for r in range(1, len(graph.ids)) if int(graph.ids[r]) in self.flagged]
        if not rows:
            return pred
        cv = predictors.PREDICTORS["cv"](graph.feats, graph.mask, T_f=pred.traj.shape[1], dt=self.dt)
        extra = np.asarray(cv[rows], np.float64)
        sizes = graph.sizes[rows].astype(np.float64) + self.p.inflate_m
        ids = graph.ids[rows].astype(pred.ids.dtype if len(pred.ids) else np.int64)
        return Prediction(t=pred.t, ids=np.concatenate([pred.ids, ids]),
                          traj=np.concatenate([pred.traj.reshape(-1, *extra.shape[1:]), extra]),
                          sizes=np.concatenate([pred.sizes.reshape(-1, 2), sizes]), latent=pred.latent)
