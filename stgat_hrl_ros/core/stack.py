"""The five pipeline stages of the GAT-HRL stack as ROS-free objects.

Each ROS node wraps exactly one stage (decode -> `step` -> encode), and the in-process policies
(`classical`, later `gat-hrl`) call the same stages in the same order once per frame, which is
why the node graph in synchronous mode reproduces the in-process episodes seed for seed.

    PerceptionStage  Observation            -> Graph            (eq. 1, sensor rig, T_h history)
    PredictionStage  Graph                  -> Prediction       (cv | ctrv | stgat: eqs. 2-4, c_t)
    PlannerStage     ego, latent            -> PlannedTrajectory (rule-based Frenet | SAC)
    RiskStage        plan, Prediction, ego  -> RiskAssessment   (III-B box overlap, 1/d penalty)
    ControllerStage  ego, plan, latent, risk -> command          (Stanley/PID | WCSAC)
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from . import predictors
from .control import (A_LAUNCH, SpeedController, SpeedParams, StanleyParams, make_command, stanley_steer,
                      stop_short_accel)
from .features import Graph, GraphHistory
from .frenet import FrenetFrame, wrap_angle
from .risk import RiskAssessment, RiskParams, assess_risk
from .sensor import FRONT_FOV_DEG, TRACK_MEMORY_S, SensorRig, TrackMemory
from .trajectory import PlannedTrajectory, generate_trajectory
from .types import EGO, Observation, Route

DT = 0.1      # [s] frame period
T_H = 10      # [frames] history
T_F = 30      # [frames] prediction horizon


# ---------------------------------------------------------------------------------- perception
class PerceptionStage:
    """Objects + ego odometry -> the spatial-temporal graph G_{t-T_h:t} (eq. 1), sensor-filtered.

    memory_s [s]: track coasting (sensor.TrackMemory), past the paper: a vehicle that left the
    camera's view stays in the graph this long, extrapolated from where it was last seen.
    """

    def __init__(self, sensor: str = "front", T_h: int = T_H, fov_deg: float = FRONT_FOV_DEG,
                 range_m: float = 50.0, max_agents: int = 64, memory_s: float = TRACK_MEMORY_S):
        self.rig = SensorRig(sensor, fov_deg=fov_deg, range_m=range_m)
        self.memory = TrackMemory(memory_s)
        self.history = GraphHistory(T_h=T_h, max_agents=max_agents, dtype=np.float64)

    def reset(self) -> None:
        self.history.reset()
        self.memory.reset()

    def step(self, obs: Observation) -> Graph:
        objs = self.memory.update(obs.t, self.rig.filter(obs.ego, obs.objects))
        self.history.push(obs.t, obs.ego, objs)
        return self.history.graph()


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
            from .stgat import load_default_predictor  # torch only when asked for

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


# ---------------------------------------------------------------------------------- planning
@dataclass
class RulePlannerParams:
    horizon: float = 3.0          # [s] plan length
    lat_accel_max: float = 2.5    # [m/s^2] curve speed limit
    preview: float = 25.0         # [m] curvature preview
    d_end: float = 0.0            # [m] lateral end point: the route lane centre
    replan_tolerance: float = 1.5 # [m] replan from the previous plan if the ego is this close to it


class PlannerStage:
    """Rule-based Frenet planner: lateral end point on the route lane centre, target speed from the
    speed limit and a curvature preview; replans every `period` frames and holds the plan between.
    The SAC planner (issue 5) plugs in behind the same `step`."""

    def __init__(self, kind: str = "rule", period: int = 5, params: RulePlannerParams = RulePlannerParams(),
                 dt: float = DT):
        if kind != "rule":
            raise ValueError(f"planner kind {kind!r} not available (rule)")
        if period < 1:
            raise ValueError(f"planner period must be >= 1 frame, got {period}")
        self.kind, self.period, self.p, self.dt = kind, period, params, dt
        self.route: Optional[Route] = None
        self.frame: Optional[FrenetFrame] = None
        self._plan: Optional[PlannedTrajectory] = None
        self._k = 0
        self._s: Optional[float] = None

    def reset(self, route: Route) -> None:
        self.route, self.frame = route, FrenetFrame(route.centerline)
        self._plan, self._k, self._s = None, 0, None

    def target_speed(self, s: float) -> float:
        ss = np.linspace(s, s + self.p.preview, 12)
        kappa = float(np.max(np.abs(self.frame.curvature_at(ss))))
        return float(min(self.route.speed_limit, np.sqrt(self.p.lat_accel_max / max(kappa, 1e-4))))

    def step(self, t: float, ego: np.ndarray, latent: np.ndarray) -> PlannedTrajectory:
        if self.route is None:
            raise RuntimeError("PlannerStage.step before reset(route)")
        replan = self._plan is None or self._k % self.period == 0
        self._k += 1
        if not replan:
            return self._plan
        s, d = self.frame.to_frenet(ego[[EGO["x"], EGO["y"]]], s_hint=self._s)
        self._s = float(s)
        heading_err = float(wrap_angle(ego[EGO["yaw"]] - self.frame.heading_at(self._s)))
        v = float(ego[EGO["speed"]])
        d0, d_dot0 = float(d), v * np.sin(heading_err)
        prev = self._plan
        if prev is not None and prev.d is not None:
            # Consistent replanning (Werling et al. 2010): start the lateral profile from where the
            # previous plan says we should be now, not from the measured offset. Restarting from
            # the measured state every 0.5 s re-anchors the reference on the tracking error, so the
            # error is never corrected (2-5 m drifts on the ring); the tracker removes it instead.
            tau = t - prev.t0
            d_ref = float(np.interp(tau, prev.times, prev.d))
            if abs(d_ref - d0) < self.p.replan_tolerance:
                d_dot_ref = float(np.interp(tau, prev.times, np.gradient(prev.d, prev.times)))
                d0, d_dot0 = d_ref, d_dot_ref
        self._plan = generate_trajectory(
            self.frame, t0=t, s0=self._s, d0=d0, d_dot0=d_dot0, v0=v,
            d_end=self.p.d_end, v_target=self.target_speed(self._s), horizon=self.p.horizon, dt=self.dt)
        return self._plan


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
    stays inf -- for drivers without an AEB (the classical tracker brakes on the plan's conflict)."""

    def __init__(self, params: RiskParams = RiskParams(), T_f: int = T_F, dt: float = DT,
                 motion_check: bool = False):
        self.params, self.T_f, self.dt = params, T_f, dt
        self.motion_check = bool(motion_check)

    def reset(self) -> None:
        pass

    def step(self, plan: PlannedTrajectory, pred: Prediction, ego: np.ndarray,
             graph: Optional[Graph] = None) -> RiskAssessment:
        ego_plan = resample_plan(plan, pred.t, self.T_f, self.dt)
        if len(pred.ids) == 0:
            return RiskAssessment(t=pred.t)
        out = assess_risk(ego_plan, ego[[EGO["length"], EGO["width"]]], pred.traj, pred.sizes, params=self.params,
                          ids=pred.ids, t=pred.t)
        if self.motion_check:
            out.motion_conflict_time = aeb_conflict_time(ego, graph, pred, self.params, self.T_f, self.dt)
        return out


def aeb_conflict_time(ego: np.ndarray, graph: Optional[Graph], pred: Optional[Prediction] = None,
                      params: RiskParams = RiskParams(), T_f: int = T_F, dt: float = DT) -> float:
    """[s] first overlap of the ego's current motion (motion_poses) with the predicted boxes and,
    given the graph, with the constant-velocity boxes of the graph's objects; inf if none."""
    motion = motion_poses(ego, T_f, dt)
    size = ego[[EGO["length"], EGO["width"]]]
    t_hit = float("inf")
    if pred is not None and len(pred.ids):
        t_hit = assess_risk(motion, size, pred.traj, pred.sizes, params=params).first_conflict_time
    if graph is not None and graph.feats.shape[1] > 1:
        cv = predictors.PREDICTORS["cv"](graph.feats, graph.mask, T_f=T_f, dt=dt)[1:]
        t_hit = min(t_hit, assess_risk(motion, size, cv, graph.sizes[1:].astype(np.float64),
                                       params=params).first_conflict_time)
    return float(t_hit)


# ---------------------------------------------------------------------------------- control
@dataclass
class TrackerParams:
    speed_preview: float = 0.5    # [s] read the plan's speed this far ahead
    risk_brake_time: float = 3.0  # [s] brake for conflicts predicted sooner than this
    stop_margin: float = 3.0      # [m] stop this far short of the predicted conflict point
    min_path: float = 12.0        # [m] the tracked path is extended straight to at least this


class ControllerStage:
    """Stanley lateral + PI speed tracking of the plan; brakes for predicted conflicts and when
    its inputs are stale (the node decides staleness and calls `brake`)."""

    def __init__(self, kind: str = "stanley", params: TrackerParams = TrackerParams(),
                 stanley: StanleyParams = StanleyParams(), speed: SpeedParams = SpeedParams(), dt: float = DT):
        if kind != "stanley":
            raise ValueError(f"controller kind {kind!r} not available (stanley)")
        self.kind, self.p, self.stanley, self.dt = kind, params, stanley, dt
        self.speed = SpeedController(speed, dt)
        self._plan_id = None
        self._frame: Optional[FrenetFrame] = None

    def reset(self, route: Optional[Route] = None) -> None:
        self.speed.reset()
        self._plan_id, self._frame = None, None

    def _path(self, plan: PlannedTrajectory) -> FrenetFrame:
        if self._plan_id is not plan:
            pts = plan.xy
            keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 0.05])
            pts = pts[keep]
            span = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1))) if len(pts) > 1 else 0.0
            ext = np.arange(1, 1 + int(np.ceil(max(self.p.min_path - span, 0.0) + 2.0)))
            tail = pts[-1] + ext[:, None] * np.array([np.cos(plan.yaw[-1]), np.sin(plan.yaw[-1])])
            self._frame = FrenetFrame(np.vstack([pts, tail]))
            self._plan_id = plan
        return self._frame

    @staticmethod
    def turn_signal(plan: PlannedTrajectory) -> int:
        dyaw = float(wrap_angle(plan.yaw[-1] - plan.yaw[0]))
        return 1 if dyaw > 0.35 else (-1 if dyaw < -0.35 else 0)

    def step(self, t: float, ego: np.ndarray, plan: PlannedTrajectory, latent: np.ndarray,
             risk: RiskAssessment) -> np.ndarray:
        frame = self._path(plan)
        steer, _ = stanley_steer(frame, ego, self.stanley)
        v = float(ego[EGO["speed"]])
        tq = t - plan.t0 + self.p.speed_preview
        v_ref = float(np.interp(tq, plan.times, plan.v))
        a_ff = float(np.interp(tq, plan.times, np.gradient(plan.v, plan.times))) if len(plan.v) > 1 else 0.0
        a = self.speed.accel_command(v, v_ref, a_ff)
        if risk.conflict and risk.first_conflict_time < self.p.risk_brake_time:
            # stop short of where the plan would meet the predicted box
            a = min(a, stop_short_accel(v, risk.first_conflict_time, self.p.stop_margin))
            v_ref = 0.0
        throttle, brake = self.speed.pedals(a, v, v_ref)
        return make_command(steer, throttle, brake, self.turn_signal(plan))


# ---------------------------------------------------------------------------------- in-process
class ClassicalStack:
    """The `classical` policy: the five stages chained in-process, exactly as the node graph runs them."""

    name = "classical"

    def __init__(self, scenario: str = "roundabout", sensor: str = "front", prediction: str = "cv",
                 planner_period: int = 5, memory_s: float = TRACK_MEMORY_S, fov_deg: float = FRONT_FOV_DEG):
        self.perception = PerceptionStage(sensor=sensor, memory_s=memory_s, fov_deg=fov_deg)
        self.prediction = PredictionStage(prediction)
        self.planner = PlannerStage("rule", period=planner_period)
        self.risk = RiskStage()
        self.controller = ControllerStage("stanley")

    def reset(self, route: Route, seed: int = 0) -> None:
        self.perception.reset()
        self.prediction.reset()
        self.planner.reset(route)
        self.risk.reset()
        self.controller.reset(route)

    def act(self, obs: Observation) -> np.ndarray:
        graph = self.perception.step(obs)
        pred = self.prediction.step(graph)
        plan = self.planner.step(obs.t, obs.ego, pred.latent)
        risk = self.risk.step(plan, pred, obs.ego, graph)
        return self.controller.step(obs.t, obs.ego, plan, pred.latent, risk)
