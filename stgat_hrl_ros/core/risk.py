"""Collision risk-aware constraint (paper III-B): ego plan vs predicted neighbours.

The ego's oriented bounding box along its planned trajectory is tested against each neighbour's
predicted box at the matching time with the separating-axis theorem (SAT), vectorised over
agents x horizon. On overlap a penalty proportional to the inverse of the relative distance is
assigned (the safety cost of the WCSAC controller):

    cost[i, k] = conflict[i, k] * exp(-t_k / tau) / max(d_i, d_floor)

    conflict   = boxes overlap (SAT), or are closer than RiskParams.margin_m (exact distance)
    risk       = max_{i, k} cost[i, k]            (0 when nothing overlaps)

    t_k  = (k + 1) * dt            [s]  time of horizon step k, relative to the assessment time t
    d_i  = centre distance ego <-> agent i at the first valid horizon step (~ now) [m]
    tau  = RiskParams.time_decay_s [s]  (inf disables the discount)
    d_floor = RiskParams.d_floor_m [m]  bounds the penalty at 1 / d_floor

Why these choices: the paper asks for 1/relative distance; the distance at the conflict step
is by construction small and nearly constant (boxes touch), so the *current* distance is the
informative one (a car 5 m away on a collision course is more urgent than one 40 m away). The
exponential discount down-weights conflicts far in the horizon, where predictions are least
reliable and there is still time to react. With d_floor = 1 m the risk is in [0, 1].

Boxes are (x, y, yaw, length, width) [m, m, rad, m, m] with (x, y) the box centre.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Tuple

import numpy as np

from .anomaly import AnomalyGuard, AnomalyParams
from .frenet import FrenetFrame, RouteFollower
from .geometry import wrap_angle
from .perception.features import FEAT, Graph
from .planning.trajectory import PlannedTrajectory
from .prediction import kinematic as predictors
from .prediction.stage import Prediction
from .types import DT, EGO, T_F, Route

A_LAUNCH = 1.0   # [m/s^2] least acceleration the AEB assumes (a car at rest may be about to pull away):
                 #     motion_poses' floor, and the StallBreaker's creep (core.control.shield)
_TOUCH_EPS = 1e-9  # [m] touching boxes count as overlapping (conservative), robust to round-off


@dataclass(frozen=True)
class RiskParams:
    d_floor_m: float = 1.0       # [m] distance floor of the 1/d penalty
    time_decay_s: float = 3.0    # [s] tau of the exp(-t/tau) discount; inf = no discount
    margin_m: float = 0.0        # [m] boxes closer than this (Euclidean) count as overlapping
    dt: float = 0.1              # [s] horizon step

    def __post_init__(self):
        if not (np.isfinite(self.d_floor_m) and self.d_floor_m > 0):
            raise ValueError(f"d_floor_m must be > 0, got {self.d_floor_m}")
        if not (self.time_decay_s > 0):
            raise ValueError(f"time_decay_s must be > 0 (inf allowed), got {self.time_decay_s}")
        if not (np.isfinite(self.margin_m) and self.margin_m >= 0):
            raise ValueError(f"margin_m must be >= 0, got {self.margin_m}")
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"dt must be > 0, got {self.dt}")


@dataclass
class RiskAssessment:
    """Result of `assess_risk`; all times relative to the assessment time t.

    risk: >= 0, 0 = no predicted overlap.  per_step_cost: (T,) max cost over agents per step.
    agent_risk: (N,) max cost over the horizon per agent.
    first_conflict_time: [s] t_k of the earliest overlap (inf if none).
    first_conflict_index: row of `pred` of that overlap (-1 if none); first_conflict_id: its id
    when `ids` was given (-1 otherwise / if none).  first_conflict_step: k (-1 if none).
    min_distance: [m] smallest ego-agent centre distance over valid steps (inf if none).
    min_gap: [m] smallest SAT separation of the un-inflated boxes (a lower bound of the box
    distance, <= 0 on overlap).
    motion_conflict_time: [s] first overlap of the ego *as it moves now* (current yaw rate, speed
    and positive acceleration, core.risk.motion_poses) with the predicted boxes or their
    constant-velocity extrapolation (inf if none): what an AEB checks, whatever the plan intends.
    motion_conflict_queued: that overlap's vehicle stands in the ego's lane ahead (standing_ahead:
    a queue, not traffic crossing or merging at a yield line); False when there is none.
    crossing_conflict_time: [s] first overlap of the ego *going on along its route now*
    (route_poses: from its current speed at A_CROSS up to V_CROSS, CROSS_STEPS frames) with the
    predicted and constant-velocity boxes (inf if none, or no crossing check): the yield gate's
    test of a gap before the ego enters a zone where it must yield (core.control.shield.YieldGate).
    crossing_conflict_standing: that overlap's vehicle stands (standing: slower than QUEUE_SPEED_MPS),
    e.g. a car waiting in or just past the junction, which the ego would stop behind inside it.
    """
    t: float = 0.0
    risk: float = 0.0
    per_step_cost: np.ndarray = field(default_factory=lambda: np.zeros(0))
    agent_risk: np.ndarray = field(default_factory=lambda: np.zeros(0))
    first_conflict_time: float = float("inf")
    first_conflict_index: int = -1
    first_conflict_id: int = -1
    first_conflict_step: int = -1
    min_distance: float = float("inf")
    min_gap: float = float("inf")
    motion_conflict_time: float = float("inf")
    motion_conflict_queued: bool = False
    crossing_conflict_time: float = float("inf")
    crossing_conflict_standing: bool = False

    @property
    def conflict(self) -> bool:
        return self.first_conflict_index >= 0


def _check_boxes(name: str, b: np.ndarray) -> np.ndarray:
    b = np.asarray(b, dtype=np.float64)
    if b.ndim < 1 or b.shape[-1] != 5:
        raise ValueError(f"{name} must have shape (..., 5) = (x, y, yaw, length, width), got {b.shape}")
    return b


def obb_sat_gap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Largest separation of boxes a, b over the 4 SAT axes [m], broadcast over leading dims.

    > 0: separated (and a lower bound of the Euclidean box distance); <= 0: overlapping (-gap is
    the smallest penetration along the 4 axes).
    """
    a = _check_boxes("a", a)
    b = _check_boxes("b", b)
    dx, dy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    ca, sa = np.cos(a[..., 2]), np.sin(a[..., 2])
    cb, sb = np.cos(b[..., 2]), np.sin(b[..., 2])
    hla, hwa = a[..., 3] / 2.0, a[..., 4] / 2.0
    hlb, hwb = b[..., 3] / 2.0, b[..., 4] / 2.0
    # |cos|, |sin| of the relative yaw: the projections of one box's axes on the other's
    C = np.abs(ca * cb + sa * sb)
    S = np.abs(sa * cb - ca * sb)
    g1 = np.abs(dx * ca + dy * sa) - (hla + hlb * C + hwb * S)    # axis: a's heading
    g2 = np.abs(-dx * sa + dy * ca) - (hwa + hlb * S + hwb * C)   # axis: a's left
    g3 = np.abs(dx * cb + dy * sb) - (hlb + hla * C + hwa * S)    # axis: b's heading
    g4 = np.abs(-dx * sb + dy * cb) - (hwb + hla * S + hwa * C)   # axis: b's left
    return np.maximum(np.maximum(g1, g2), np.maximum(g3, g4))


def obb_overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """bool (...): do oriented boxes a (..., 5) and b (..., 5) intersect (touching counts)?"""
    return obb_sat_gap(a, b) <= _TOUCH_EPS


def obb_corners(b: np.ndarray) -> np.ndarray:
    """(..., 4, 2) corners of boxes (..., 5), counter-clockwise from front-left."""
    b = _check_boxes("b", b)
    c, s = np.cos(b[..., 2])[..., None], np.sin(b[..., 2])[..., None]
    lx = np.array([1.0, -1.0, -1.0, 1.0]) * (b[..., 3, None] / 2.0)
    ly = np.array([1.0, 1.0, -1.0, -1.0]) * (b[..., 4, None] / 2.0)
    return np.stack([b[..., 0, None] + c * lx - s * ly, b[..., 1, None] + s * lx + c * ly], axis=-1)


_NEXT = np.array([1, 2, 3, 0])


def _disjoint_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Euclidean distance of *non-overlapping* boxes a, b (P, 5): for disjoint convex polygons the
    closest pair is a vertex of one against an edge of the other (4 x 4 x 2 point-segment tests)."""
    P = a.shape[0]
    start = obb_corners(np.concatenate([a, b])).reshape(2, P, 4, 2).swapaxes(0, 1)  # (P, 2, 4, 2)
    edge = start[:, :, _NEXT] - start
    rel = start[:, ::-1, :, None, :] - start[:, :, None, :, :]           # B's corners vs A's edges, and A vs B
    e = edge[:, :, None]
    t = np.clip(np.sum(rel * e, -1) / np.sum(e * e, -1), 0.0, 1.0)
    diff = rel - t[..., None] * e
    return np.sqrt(np.min(np.sum(diff * diff, -1).reshape(P, -1), axis=1))


def obb_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Exact Euclidean distance between boxes a, b (..., 5) [m]; 0 where they overlap."""
    a, b = np.broadcast_arrays(_check_boxes("a", a), _check_boxes("b", b))
    shape = a.shape[:-1]
    a, b = a.reshape(-1, 5), b.reshape(-1, 5)
    out = np.zeros(a.shape[0])
    apart = ~obb_overlap(a, b)
    if apart.any():
        out[apart] = _disjoint_distance(a[apart], b[apart])
    return out.reshape(shape)


def assess_risk(
    ego_plan: np.ndarray,
    ego_size: np.ndarray,
    pred: np.ndarray,
    sizes: np.ndarray,
    valid: Optional[np.ndarray] = None,
    dt: Optional[float] = None,
    margin: Optional[float] = None,
    params: Optional[RiskParams] = None,
    ids: Optional[np.ndarray] = None,
    t: float = 0.0,
) -> RiskAssessment:
    """Risk of the ego plan against predicted neighbours (formula: module docstring).

    ego_plan: (T, 3) ego [x, y, yaw] at times t + dt, ..., t + T*dt [m, m, rad].
    ego_size: (2,) [length, width] m.  pred: (N, T, 3) neighbours' [x, y, yaw] at the same times.
    sizes: (N, 2) [length, width] m.  valid: optional (N, T) bool, False steps are ignored
    (may hold NaN).  dt / margin override params.dt / params.margin_m; with margin > 0 a step
    counts as a conflict when the boxes overlap or are closer than margin [m] (exact distance).
    ids: optional (N,) ids for first_conflict_id.  t: [s] stamped into the result.
    """
    p = params or RiskParams()
    dt = p.dt if dt is None else float(dt)
    margin = p.margin_m if margin is None else float(margin)
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be > 0, got {dt}")
    if not (np.isfinite(margin) and margin >= 0):
        raise ValueError(f"margin must be >= 0, got {margin}")
    plan = np.asarray(ego_plan, dtype=np.float64)
    if plan.ndim != 2 or plan.shape[1] != 3:
        raise ValueError(f"ego_plan must have shape (T, 3) = [x, y, yaw], got {plan.shape}")
    T = plan.shape[0]
    if not np.all(np.isfinite(plan)):
        raise ValueError("ego_plan contains NaN or inf")
    esz = np.asarray(ego_size, dtype=np.float64)
    if esz.shape != (2,) or not np.all(np.isfinite(esz)) or np.any(esz <= 0):
        raise ValueError(f"ego_size must be (2,) positive [length, width], got {esz}")
    pr = np.asarray(pred, dtype=np.float64)
    if pr.size == 0:
        pr = pr.reshape(0, T, 3)
    if pr.ndim != 3 or pr.shape[1:] != (T, 3):
        raise ValueError(f"pred must have shape (N, {T}, 3) matching ego_plan, got {pr.shape}")
    N = pr.shape[0]
    sz = np.asarray(sizes, dtype=np.float64).reshape(-1, 2) if N == 0 else np.asarray(sizes, dtype=np.float64)
    if sz.shape != (N, 2):
        raise ValueError(f"sizes must have shape ({N}, 2), got {sz.shape}")
    if not np.all(np.isfinite(sz)) or np.any(sz <= 0):
        raise ValueError("sizes must be finite and positive")
    if valid is None:
        v = np.ones((N, T), dtype=bool)
    else:
        v = np.asarray(valid, dtype=bool)
        if v.shape != (N, T):
            raise ValueError(f"valid must have shape ({N}, {T}), got {v.shape}")
    if not np.all(np.isfinite(pr[v])):
        raise ValueError("pred contains NaN or inf at valid steps (mark missing steps False in valid)")
    if ids is not None:
        ids = np.asarray(ids)
        if ids.shape != (N,):
            raise ValueError(f"ids must have shape ({N},), got {ids.shape}")

    out = RiskAssessment(t=float(t), per_step_cost=np.zeros(T), agent_risk=np.zeros(N))
    if N == 0 or T == 0 or not v.any():
        return out
    prz = np.where(v[..., None], pr, 0.0)  # keep NaNs of invalid steps out of the arithmetic
    ego_box = np.empty((1, T, 5))
    ego_box[0, :, :3] = plan
    ego_box[0, :, 3:] = esz
    nb = np.empty((N, T, 5))
    nb[..., :3] = prz
    nb[..., 3:] = sz[:, None, :]

    gap = obb_sat_gap(ego_box, nb)                                        # (N, T)
    overlap = (gap <= _TOUCH_EPS) & v
    if margin > 0:
        # exact "closer than margin": the SAT gap is a lower bound of the box distance, so only
        # pairs with gap <= margin can qualify; the exact distance runs on those few only
        # (inflating the rectangle instead would accept up to sqrt(2)*margin at the corners)
        cand = (gap <= margin) & ~overlap & v
        if cand.any():
            near = _disjoint_distance(np.broadcast_to(ego_box, nb.shape)[cand], nb[cand]) <= margin
            overlap[cand] = near
    dist = np.hypot(prz[..., 0] - plan[None, :, 0], prz[..., 1] - plan[None, :, 1])
    out.min_distance = float(np.min(dist[v]))
    out.min_gap = float(np.min(gap[v]))
    if not overlap.any():
        return out

    first_valid = np.argmax(v, axis=1)                                    # (N,)
    d_ref = dist[np.arange(N), first_valid]                               # ~ current distance
    t_k = dt * np.arange(1, T + 1)
    w = np.exp(-t_k / p.time_decay_s) if np.isfinite(p.time_decay_s) else np.ones(T)
    cost = overlap * (w[None, :] / np.maximum(d_ref, p.d_floor_m)[:, None])  # (N, T)
    out.per_step_cost = cost.max(axis=0)
    out.agent_risk = cost.max(axis=1)
    out.risk = float(out.agent_risk.max())
    k = int(np.argmax(overlap.any(axis=0)))
    i = int(np.argmax(np.where(overlap[:, k], cost[:, k], -1.0)))
    out.first_conflict_step = k
    out.first_conflict_time = float(t_k[k])
    out.first_conflict_index = i
    out.first_conflict_id = int(ids[i]) if ids is not None else -1
    return out


def resample_plan(plan: PlannedTrajectory, t: float, steps: int, dt: float = DT) -> np.ndarray:
    """Plan poses (steps, 3) [x, y, yaw] at absolute times t + dt .. t + steps*dt; beyond the end
    the plan is extended at its final speed and heading."""
    tq = t + dt * np.arange(1, steps + 1) - plan.t0
    times = plan.times
    x = np.interp(tq, times, plan.xy[:, 0])
    y = np.interp(tq, times, plan.xy[:, 1])
    yaw = np.interp(tq, times, np.unwrap(plan.yaw))
    beyond = tq > times[-1]
    if np.any(beyond):
        extra = (tq[beyond] - times[-1]) * plan.v[-1]
        x[beyond] += extra * np.cos(plan.yaw[-1])
        y[beyond] += extra * np.sin(plan.yaw[-1])
    return np.stack([x, y, wrap_angle(yaw)], axis=-1)


def motion_poses(ego: np.ndarray, steps: int, dt: float = DT, a_min: float = A_LAUNCH) -> np.ndarray:
    """Poses (steps, 3) [x, y, yaw] of the ego at t + dt .. t + steps*dt if it keeps its current
    yaw rate, speed and longitudinal acceleration, the latter at least a_min [m/s^2]: the AEB's
    view, where the car goes, not where the plan wants it (a plan replanned from standstill barely
    moves, or swerves, while the car accelerates straight ahead). The floor matters at rest: with
    zero speed and acceleration the car "goes nowhere", the AEB never objects to the next throttle,
    and a stop-go ratchet creeps the ego into a queued car. Integrated in 10 sub-steps per frame."""
    yaw = float(ego[EGO["yaw"]])
    v = max(float(ego[EGO["speed"]]), 0.0)
    a = max(float(ego[EGO["ax"]] * np.cos(yaw) + ego[EGO["ay"]] * np.sin(yaw)), a_min)
    w = float(ego[EGO["yaw_rate"]])
    h = dt / 10.0
    tau = h * np.arange(1, 10 * steps + 1)
    th = yaw + w * tau
    vel = v + a * tau
    x = float(ego[EGO["x"]]) + np.cumsum(vel * np.cos(th)) * h
    y = float(ego[EGO["y"]]) + np.cumsum(vel * np.sin(th)) * h
    k = slice(9, None, 10)
    return np.stack([x[k], y[k], wrap_angle(th[k])], axis=-1)


# ---------------------------------------------------------------------------------- risk
class RiskStage:
    """Ego plan vs predicted neighbour boxes over the horizon (paper III-B). Also, for an AEB
    (RiskAssessment.motion_conflict_time): the ego's current motion (motion_poses) against the
    same boxes and, given the graph, against constant-velocity boxes -- an AEB assumes the others
    keep their current motion (a learned predictor may expect a queued car to pull away).
    motion_check: compute that AEB time (two more box sweeps, the risk stage's main cost); off, it
    stays inf -- for drivers without an AEB (the classical tracker brakes on the plan's conflict).
    anomaly: the risk-constrained response (core.anomaly.AnomalyGuard; None = off): vehicles that
    do not move as predicted are checked with their constant-velocity boxes too (needs the graph).
    crossing_check: compute RiskAssessment.crossing_conflict_time, the ego going on along the route
    given to reset (route_poses) against the same boxes: the yield gate's gap test (needs the graph
    and the route; without a route it stays inf)."""

    def __init__(self, params: RiskParams = RiskParams(), T_f: int = T_F, dt: float = DT,
                 motion_check: bool = False, anomaly: Optional[AnomalyParams] = None, crossing_check: bool = False):
        self.params, self.T_f, self.dt = params, T_f, dt
        self.motion_check = bool(motion_check)
        self.crossing_check = bool(crossing_check)
        self.guard = None if anomaly is None else AnomalyGuard(anomaly, T_f=T_f, dt=dt)
        self._route: Optional[RouteFollower] = None

    @property
    def needs_graph(self) -> bool:
        return self.motion_check or self.crossing_check or self.guard is not None

    def reset(self, route: Optional[Route] = None) -> None:
        """route: the episode's (the crossing check follows its centre line; None = no crossing check)."""
        if self.guard is not None:
            self.guard.reset()
        self._route = RouteFollower(route.centerline) if self.crossing_check and route is not None else None

    def step(self, plan: PlannedTrajectory, pred: Prediction, ego: np.ndarray,
             graph: Optional[Graph] = None) -> RiskAssessment:
        if self.guard is not None:
            pred = self.guard.step(graph, pred)
        ego_plan = resample_plan(plan, pred.t, self.T_f, self.dt)
        if len(pred.ids) == 0:
            return RiskAssessment(t=pred.t)
        out = assess_risk(ego_plan, ego[[EGO["length"], EGO["width"]]], pred.traj, pred.sizes, params=self.params,
                          ids=pred.ids, t=pred.t)
        if self.motion_check:
            out.motion_conflict_time, oid = aeb_conflict(ego, graph, pred, self.params, self.T_f, self.dt)
            out.motion_conflict_queued = standing_ahead(ego, graph, oid)
        if self._route is not None:
            poses = route_poses(self._route.frame, self._route.s(ego[[EGO["x"], EGO["y"]]]), float(ego[EGO["speed"]]),
                                dt=self.dt)
            out.crossing_conflict_time, cid = first_overlap(poses, ego[[EGO["length"], EGO["width"]]], graph, pred,
                                                            self.params, self.dt)
            out.crossing_conflict_standing = standing(graph, cid)
        return out


def aeb_conflict(ego: np.ndarray, graph: Optional[Graph], pred: Optional[Prediction] = None,
                 params: RiskParams = RiskParams(), T_f: int = T_F, dt: float = DT) -> Tuple[float, int]:
    """([s] time, id) of the first overlap of the ego's current motion (motion_poses) with the
    predicted boxes and, given the graph, with the constant-velocity boxes of the graph's objects;
    (inf, -1) if none (the predicted boxes win a tie)."""
    return first_overlap(motion_poses(ego, T_f, dt), ego[[EGO["length"], EGO["width"]]], graph, pred, params, dt)


def first_overlap(poses: np.ndarray, size: np.ndarray, graph: Optional[Graph], pred: Optional[Prediction],
                  params: RiskParams = RiskParams(), dt: float = DT) -> Tuple[float, int]:
    """([s] time, id) of the first overlap of the ego poses (T, 3) at t + dt .. t + T*dt with the
    predicted boxes (over their horizon, at most T) and, given the graph, with the graph's objects'
    constant-velocity boxes over all T; (inf, -1) if none (the predicted boxes win a tie)."""
    t_hit, oid = float("inf"), -1
    if pred is not None and len(pred.ids):
        k = min(len(poses), pred.traj.shape[1])
        r = assess_risk(poses[:k], size, pred.traj[:, :k], pred.sizes, params=params, ids=pred.ids)
        t_hit, oid = float(r.first_conflict_time), int(r.first_conflict_id)
    if graph is not None and graph.feats.shape[1] > 1:
        cv = predictors.PREDICTORS["cv"](graph.feats, graph.mask, T_f=len(poses), dt=dt)[1:]
        r = assess_risk(poses, size, cv, graph.sizes[1:].astype(np.float64), params=params, ids=graph.ids[1:])
        if r.first_conflict_time < t_hit:
            t_hit, oid = float(r.first_conflict_time), int(r.first_conflict_id)
    return t_hit, oid


A_CROSS = 1.5     # [m/s^2] route_poses: the crossing check's acceleration (a brisk start from a stop line)
V_CROSS = 6.0     # [m/s] the speed it accelerates to (a junction crossing), or the ego's if faster
CROSS_STEPS = 100  # [frames] its horizon: 10 s, longer than the predictor's (constant velocity beyond),
                   #     because it must cover what the YieldGate asks of it: the time to clear a run of
                   #     yield zones from the line (a five-way run of 30 m and the car's length take some
                   #     8 s from a standstill) and the gap after it. With 6 s, a car due in the last
                   #     seconds of a crossing was no conflict (FINDINGS 30)


def crossing_time(distance: float, v: float, a: float = A_CROSS, v_max: float = V_CROSS) -> float:
    """[s] the time route_poses' motion takes to cover `distance` [m] from speed v [m/s]."""
    d, v0 = max(float(distance), 0.0), max(float(v), 0.0)
    vm = max(float(v_max), v0)
    d_up = (vm * vm - v0 * v0) / (2.0 * a)
    if d <= d_up:
        return (np.sqrt(v0 * v0 + 2.0 * a * d) - v0) / a
    return (vm - v0) / a + (d - d_up) / vm


def route_poses(frame: FrenetFrame, s: float, v: float, steps: int = CROSS_STEPS, dt: float = DT,
                a: float = A_CROSS, v_max: float = V_CROSS) -> np.ndarray:
    """Poses (steps, 3) [x, y, yaw] of the ego going on along its route (frame: the route's
    centre line) from arc length s [m] and speed v [m/s], accelerating at a [m/s^2] up to v_max
    (or keeping v if faster), at t + dt .. t + steps*dt: where the car would be if it went now."""
    v0 = max(float(v), 0.0)
    vm = max(float(v_max), v0)
    tau = dt * np.arange(1, steps + 1)
    t_up = (vm - v0) / a if a > 0 else np.inf
    up = np.minimum(tau, t_up)
    ss = float(s) + v0 * up + 0.5 * a * up ** 2 + vm * (tau - up)
    return np.column_stack([frame.point_at(ss), frame.heading_at(ss)])


def aeb_conflict_time(ego: np.ndarray, graph: Optional[Graph], pred: Optional[Prediction] = None,
                      params: RiskParams = RiskParams(), T_f: int = T_F, dt: float = DT) -> float:
    """[s] aeb_conflict's time alone."""
    return aeb_conflict(ego, graph, pred, params, T_f, dt)[0]


QUEUE_LATERAL_M = 2.0                 # [m] standing_ahead: centre within this of the ego's heading line
QUEUE_HEADING_RAD = np.radians(35.0)  # [rad] heading within this of the ego's
QUEUE_SPEED_MPS = 1.5                 # [m/s] slower than this (noisy speeds of a standing car stay below)


def newest_features(graph: Optional[Graph], oid: int) -> Optional[np.ndarray]:
    """The features (N_FEATURES,) of object `oid` in its newest observed frame of the graph, None
    if the graph has no such object (or never saw it)."""
    if graph is None or oid < 0:
        return None
    rows = np.flatnonzero(graph.ids == oid)
    if len(rows) == 0:
        return None
    seen = np.flatnonzero(graph.mask[:, rows[0]])
    return graph.feats[seen[-1], rows[0]] if len(seen) else None


def standing(graph: Optional[Graph], oid: int) -> bool:
    """Whether object `oid` of the graph (its newest observed frame) is slower than QUEUE_SPEED_MPS."""
    f = newest_features(graph, oid)
    return f is not None and float(np.hypot(f[FEAT["vx"]], f[FEAT["vy"]])) < QUEUE_SPEED_MPS


def standing_ahead(ego: np.ndarray, graph: Optional[Graph], oid: int) -> bool:
    """Whether object `oid` of the graph (its newest observed frame) stands in the ego's lane ahead:
    in front of the ego, within QUEUE_LATERAL_M of its heading line, heading the same way
    (QUEUE_HEADING_RAD) and slower than QUEUE_SPEED_MPS -- the car ahead in a queue, as opposed to
    a car crossing or merging at a yield line. Reads the sensor's graph only (no map)."""
    f = newest_features(graph, oid)
    if f is None or not standing(graph, oid):
        return False
    x, y, yaw = (float(ego[EGO[k]]) for k in ("x", "y", "yaw"))
    dx, dy = float(f[FEAT["x"]]) - x, float(f[FEAT["y"]]) - y
    ahead = dx * np.cos(yaw) + dy * np.sin(yaw)
    lateral = -dx * np.sin(yaw) + dy * np.cos(yaw)
    return bool(ahead > 0.0 and abs(lateral) < QUEUE_LATERAL_M
                and abs(float(wrap_angle(float(f[FEAT["yaw"]]) - yaw))) < QUEUE_HEADING_RAD)
