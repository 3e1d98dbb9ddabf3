"""The learned stages of GAT-HRL (paper III-B): SAC path planner + WCSAC tracking controller.

Both are ROS-free objects with exactly the `step` signatures of the classical stages in
`core/stack.py`, so `planner_node` / `controller_node` and the in-process policies swap them in:

    SACPlanner.step(t, ego, latent)                  -> PlannedTrajectory   (like PlannerStage)
    WCSACController.step(t, ego, plan, latent, risk) -> cmd (4,)            (like ControllerStage)

States (eqs. 5-7; every component scaled to O(1), names in PLANNER_FIELDS / CONTROLLER_FIELDS):

    s^p = [x^s, y^d, v, a, phi, v^1 (left), v^2 (right), v^3 (route id)]          eq. 5
          + additions from the route (the navigation instruction every driver gets): remaining
          distance, curve speed limit ahead, distance to / inside the next conflict zone where
          the ego must yield, scenario one-hot
    s^c = [v, D, phi, D_pre, phi_pre]  (control.tracking_errors on the plan)        eq. 6
          + additions: plan speed reference and its change, curvature feed-forward, applied
          steer, the risk module's output (risk, time to first conflict, closest distance)
    s-bar = concat(s, c_t)                                                          eq. 7

`c_t` is what the caller passes as `latent`:
    context "stgat": the ST-GAT ego scene latent (PredictionStage("stgat").latent, D = 32)
    context "mlp"  : the same per-object features (eq. 1, current frame, ego frame, nearest
                     K = 6 + presence flag) flattened; the actor/critic MLP is the encoder
                     (the `hrl-mlp` ablation: no ST-GAT)
    context "none" : D = 0 (used while ST-GAT weights are unavailable)
`context_vector(kind, graph, prediction)` computes it, the same way in-process and in the nodes.

Actions (policy space [-1, 1]^|A|, tanh-squashed):
    planner    a^p = (v^d, v^s): lateral end point d_end = a0 * lane_width [m] (left +),
               target speed v_target = (a1 + 1) / 2 * v_max [m/s]      -> generate_trajectory
    controller a^c = (u^1, u^2, u^3): steer (normalised), one throttle(+)/brake(-) axis,
               turn signal (rounded to -1/0/+1)                          -> CMD_FIELDS command

Weights files ("stgat_hrl_ros.hrl/1"): the actor's state dict + dims + hidden sizes + the state
field list + context kind, written by training/ and loaded here (torch weights_only=True).
"""
from __future__ import annotations

import hashlib
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Optional, Sequence

import numpy as np

from .control import StallBreaker, StallBreakerParams, aeb_override, tracking_errors
from .features import FEAT, Graph, to_ego_frame
from .frenet import FrenetFrame, wrap_angle
from .risk import RiskAssessment
from .sensor import FRONT_FOV_DEG, TRACK_MEMORY_S
from .stack import (DT, ClassicalStack, aeb_conflict_time, PerceptionStage, PlannerStage, Prediction, PredictionStage,
                    RiskStage, RulePlannerParams)
from .trajectory import PlannedTrajectory, generate_trajectory
from .types import CMD, EGO, MAX_STEER, Observation, Route

HRL_FORMAT = "stgat_hrl_ros.hrl/1"
WEIGHTS_DIR = Path(__file__).resolve().parent.parent / "weights"
CONTEXTS = ("stgat", "mlp", "none")
SCENARIO_INDEX = {"roundabout": 0, "fiveway": 1}
MLP_K = 6                    # nearest neighbours in the `mlp` context
MLP_OBJ_FEATS = 8            # per neighbour: x, y, cos yaw, sin yaw, vx, vy, p, present
V_SCALE = 10.0               # [m/s]
A_SCALE = 3.0                # [m/s^2]
POS_SCALE = 20.0             # [m]

PLANNER_FIELDS = (
    "progress",        # s / route length (eq. 5 x^s)
    "remaining",       # (route length - s) / 100 m
    "d",               # d / lane width (eq. 5 y^d)
    "v",               # v / 10 m/s
    "a",               # longitudinal accel / 3 m/s^2
    "phi",             # heading error [rad] (eq. 5 yaw)
    "signal_left",     # eq. 5 v^1: route turns left
    "signal_right",    # eq. 5 v^2: route turns right
    "route_id",        # eq. 5 v^3: route id / 25
    "v_curve",         # curvature-limited speed over the next 25 m / 10 m/s
    "yield_dist",      # distance to the next conflict zone the ego must yield at / 50 m (clipped 1)
    "in_yield_zone",   # 1 inside such a zone
    "scenario_roundabout",
    "scenario_fiveway",
)
CONTROLLER_FIELDS = (
    "v",               # eq. 6 v / 10
    "D",               # eq. 6 lateral distance to the plan / 2 m
    "phi",             # eq. 6 heading error [rad]
    "D_pre",           # eq. 6 at the preview point / 2 m
    "phi_pre",         # eq. 6 [rad]
    "v_ref",           # plan speed 0.5 s ahead / 10
    "v_err",           # (v_ref - v) / 5
    "a_ref",           # plan acceleration / 3
    "kappa_ff",        # path curvature * wheelbase (steering feed-forward)
    "kappa_pre",       # curvature at the preview point * wheelbase
    "steer",           # applied front-wheel angle / MAX_STEER
    "risk",            # RiskAssessment.risk in [0, 1]
    "ttc",             # min(first conflict time, 3 s) / 3 (1 = none)
    "min_dist",        # min(closest predicted distance, 30 m) / 30
    "signal",          # the plan's turn (-1/0/+1)
)
PLANNER_ACT_DIM = 2
CONTROLLER_ACT_DIM = 3


class HRLWeightsError(RuntimeError):
    """A hierarchical-policy weights file is missing, corrupt, or does not match its use."""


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


def yield_zones(route: Route):
    """[(s_start, s_end)] [m] of the route's conflict zones where the ego must yield."""
    return [(z.s_start, z.s_end) for z in route.conflict_zones if not z.ego_has_priority]


def yield_features(zones, s: float, scale: float):
    """(distance to the next yield zone / scale, clipped at 1; 0 inside one, 1 if none ahead) and
    (1 inside a yield zone else 0) at route position s [m]."""
    yd = 1.0
    for s0, s1 in zones:
        if s0 <= s <= s1:
            return 0.0, 1.0
        if s < s0:
            yd = min(yd, (s0 - s) / scale)
    return yd, 0.0


# ------------------------------------------------------------------------------------ weights
def save_policy(path, actor_state: Dict, obs_dim: int, act_dim: int, hidden: Sequence[int], meta: Dict) -> str:
    """Write a policy weights file (actor only); returns its sha256."""
    import torch

    from ..utils import atomic_write_bytes

    blob = {"format": HRL_FORMAT, "obs_dim": int(obs_dim), "act_dim": int(act_dim),
            "hidden": [int(h) for h in hidden],
            "actor": {k: v.detach().cpu().clone() for k, v in actor_state.items()},
            "meta": json.dumps(meta, sort_keys=True)}
    buf = io.BytesIO()
    torch.save(blob, buf)
    data = buf.getvalue()
    atomic_write_bytes(path, data)
    return hashlib.sha256(data).hexdigest()


class PolicyNet:
    """Deterministic actor a = tanh(mu(s)) loaded from a weights file, for inference."""

    def __init__(self, path, expect: Optional[Dict] = None, check_manifest: bool = True):
        import torch

        from .sac import Actor

        path = Path(path)
        if not path.is_file():
            raise HRLWeightsError(f"hierarchical-policy weights not found: {path} "
                                  f"(train them with `stgat-hrl train`)")
        data = path.read_bytes()
        self.sha256 = hashlib.sha256(data).hexdigest()
        mpath = path.with_suffix(".json")
        if check_manifest and mpath.is_file():
            want = json.loads(mpath.read_text()).get("sha256")
            if want != self.sha256:
                raise HRLWeightsError(f"sha256 of {path} does not match its manifest {mpath}")
        try:
            blob = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
        except Exception as exc:
            raise HRLWeightsError(f"{path} is not a loadable weights file ({type(exc).__name__}: {exc})") from exc
        if not isinstance(blob, dict) or blob.get("format") != HRL_FORMAT:
            raise HRLWeightsError(f"{path} is not a {HRL_FORMAT} weights file")
        self.meta = json.loads(blob["meta"])
        for key, val in (expect or {}).items():
            if self.meta.get(key) != val:
                raise HRLWeightsError(f"{path}: {key} is {self.meta.get(key)!r}, expected {val!r}")
        self.obs_dim, self.act_dim = int(blob["obs_dim"]), int(blob["act_dim"])
        self.actor = Actor(self.obs_dim, self.act_dim, tuple(blob["hidden"]))
        try:
            self.actor.load_state_dict(blob["actor"])
        except RuntimeError as exc:
            raise HRLWeightsError(f"{path}: actor weights do not match ({exc})") from exc
        self.actor.eval()
        self._torch = torch

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, np.float32)
        if obs.shape != (self.obs_dim,):
            raise ValueError(f"policy expects obs ({self.obs_dim},), got {obs.shape}")
        with self._torch.inference_mode():
            mean, _ = self.actor(self._torch.from_numpy(obs)[None])
            return self._torch.tanh(mean)[0].numpy().astype(np.float64)


def default_weights(stage: str, context: str, scenario: str) -> Path:
    """weights/hrl_<stage>_<context>_<scenario>.pt if present, else ..._both.pt."""
    own = WEIGHTS_DIR / f"hrl_{stage}_{context}_{scenario}.pt"
    return own if own.is_file() else WEIGHTS_DIR / f"hrl_{stage}_{context}_both.pt"


# ------------------------------------------------------------------------------------ planner
@dataclass
class SACPlannerParams:
    horizon: float = 3.0          # [s] plan length
    lat_accel_max: float = 2.5    # [m/s^2] curve speed used for the v_curve state feature
    preview: float = 25.0         # [m] curvature preview of v_curve
    yield_range: float = 50.0     # [m] scale of the yield-zone distance feature


class SACPlanner:
    """SAC path planner in the Frenet frame (eqs. 5, 7, 8): replans every `period` frames with
    (d_end, v_target) = pi_1(s-bar^p) and holds the plan between. `policy` is a callable
    obs -> action in [-1, 1]^2 (a PolicyNet, or the training loop's agent)."""

    kind = "sac"

    def __init__(self, policy=None, context: str = "none", scenario: str = "roundabout", period: int = 5,
                 params: SACPlannerParams = SACPlannerParams(), dt: float = DT, latent_dim: int = 32):
        if period < 1:
            raise ValueError(f"planner period must be >= 1 frame, got {period}")
        if scenario not in SCENARIO_INDEX:
            raise ValueError(f"scenario must be one of {tuple(SCENARIO_INDEX)}, got {scenario!r}")
        self.policy, self.context, self.scenario = policy, context, scenario
        self.period, self.p, self.dt = period, params, dt
        self.obs_dim = len(PLANNER_FIELDS) + context_dim(context, latent_dim)
        self._rule = PlannerStage("rule", period=1, params=RulePlannerParams(horizon=params.horizon,
                                  lat_accel_max=params.lat_accel_max, preview=params.preview), dt=dt)
        self.route: Optional[Route] = None
        self.frame: Optional[FrenetFrame] = None
        self._plan: Optional[PlannedTrajectory] = None
        self._k = 0
        self._s: Optional[float] = None
        self.last_obs: Optional[np.ndarray] = None
        self.last_action: Optional[np.ndarray] = None

    def reset(self, route: Route) -> None:
        self.route, self.frame = route, FrenetFrame(route.centerline)
        self._rule.reset(route)
        self._yield = yield_zones(route)
        self._plan, self._k, self._s = None, 0, None
        self.last_obs, self.last_action = None, None

    @property
    def v_max(self) -> float:
        return float(self.route.speed_limit)

    def state(self, ego: np.ndarray, latent: np.ndarray) -> np.ndarray:
        """s-bar^p (eq. 7) for the ego now; updates the Frenet s hint."""
        s, d = self.frame.to_frenet(ego[[EGO["x"], EGO["y"]]], s_hint=self._s)
        self._s = s = float(s)
        d = float(d)
        yaw = float(ego[EGO["yaw"]])
        phi = float(wrap_angle(yaw - self.frame.heading_at(s)))
        a_lon = float(ego[EGO["ax"]] * np.cos(yaw) + ego[EGO["ay"]] * np.sin(yaw))
        L = self.frame.length
        yd, inside = yield_features(self._yield, s, self.p.yield_range)
        sc = np.zeros(2)
        sc[SCENARIO_INDEX[self.scenario]] = 1.0
        base = np.array([
            s / max(L, 1.0), (L - s) / 100.0, d / self.route.lane_width, ego[EGO["speed"]] / V_SCALE,
            np.clip(a_lon / A_SCALE, -3, 3), phi, float(self.route.turn > 0), float(self.route.turn < 0),
            self.route.route_id / 25.0, self._rule.target_speed(s) / V_SCALE, min(yd, 1.0), inside, *sc,
        ])
        return with_context("planner", base, latent, self.context, self.obs_dim)

    def action_to_targets(self, action: np.ndarray):
        """policy action in [-1, 1]^2 -> (d_end [m], v_target [m/s])."""
        a = np.clip(np.asarray(action, np.float64), -1.0, 1.0)
        return float(a[0] * self.route.lane_width), float(0.5 * (a[1] + 1.0) * self.v_max)

    def targets_to_action(self, d_end: float, v_target: float) -> np.ndarray:
        return np.clip(np.array([d_end / self.route.lane_width, 2.0 * v_target / self.v_max - 1.0]), -1, 1)

    def rule_action(self, ego: np.ndarray) -> np.ndarray:
        """The rule-based planner's choice (d_end = 0, curve-limited speed) as a policy action:
        the demonstration used to initialise the SAC planner."""
        s, _ = self.frame.to_frenet(ego[[EGO["x"], EGO["y"]]], s_hint=self._s)
        return self.targets_to_action(0.0, self._rule.target_speed(float(s)))

    def plan_from_action(self, t: float, ego: np.ndarray, action: np.ndarray) -> PlannedTrajectory:
        """generate_trajectory from the ego's Frenet state with the action's (d_end, v_target)."""
        s, d = self.frame.to_frenet(ego[[EGO["x"], EGO["y"]]], s_hint=self._s)
        self._s = s = float(s)
        phi = float(wrap_angle(ego[EGO["yaw"]] - self.frame.heading_at(s)))
        v = float(ego[EGO["speed"]])
        d_end, v_target = self.action_to_targets(action)
        return generate_trajectory(self.frame, t0=t, s0=s, d0=float(d), d_dot0=v * np.sin(phi), v0=v,
                                   d_end=d_end, v_target=v_target, horizon=self.p.horizon, dt=self.dt)

    def needs_replan(self) -> bool:
        """True when the next `step` computes a new plan (every `period` frames)."""
        return self._plan is None or self._k % self.period == 0

    def step(self, t: float, ego: np.ndarray, latent: np.ndarray, action: Optional[np.ndarray] = None
             ) -> PlannedTrajectory:
        """Same contract as PlannerStage.step. `action` (training only) overrides the policy."""
        if self.route is None:
            raise RuntimeError("SACPlanner.step before reset(route)")
        replan = self.needs_replan()
        self._k += 1
        if not replan:
            return self._plan
        obs = self.state(ego, latent)
        if action is None:
            if self.policy is None:
                raise RuntimeError("SACPlanner has no policy (load weights or pass action=)")
            action = self.policy(obs)
        self.last_obs, self.last_action = obs, np.asarray(action, np.float64)
        self._plan = self.plan_from_action(t, ego, action)
        return self._plan


# ------------------------------------------------------------------------------------ controller
@dataclass
class WCSACControllerParams:
    preview_s: float = 1.0        # [s] eq. 6 preview time
    speed_preview: float = 0.5    # [s] plan speed reference read this far ahead
    min_path: float = 12.0        # [m] the tracked path is extended straight to at least this
    wheelbase: float = 5.0        # [m] curvature feed-forward scale
    aeb_time: float = 0.0         # [s] AEB shield: brake (stop short) when the ego's current motion
                                  #     meets a predicted box sooner than this; 0 = off
    aeb_margin: float = 1.0       # [m] stop this far short of that point
    stall_s: float = 0.0          # [s] standoff release (core.control.StallBreaker) after this long at
                                  #     rest; 0 = off. Needs the AEB (its motion check is the release test)

    def __post_init__(self):
        if self.stall_s > 0.0 and not self.aeb_time > 0.0:
            raise ValueError(f"stall_s={self.stall_s} needs the AEB (aeb_time > 0): the release is "
                             "tested on the AEB's motion check")


def plan_frame(plan: PlannedTrajectory, min_path: float = 12.0) -> FrenetFrame:
    """The plan's xy as a FrenetFrame, extended straight so it is at least `min_path` long
    (same construction as ControllerStage._path, so both trackers see the same line)."""
    pts = plan.xy
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 0.05])
    pts = pts[keep]
    span = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1))) if len(pts) > 1 else 0.0
    ext = np.arange(1, 1 + int(np.ceil(max(min_path - span, 0.0) + 2.0)))
    tail = pts[-1] + ext[:, None] * np.array([np.cos(plan.yaw[-1]), np.sin(plan.yaw[-1])])
    return FrenetFrame(np.vstack([pts, tail]))


def plan_turn_signal(plan: PlannedTrajectory) -> int:
    dyaw = float(wrap_angle(plan.yaw[-1] - plan.yaw[0]))
    return 1 if dyaw > 0.35 else (-1 if dyaw < -0.35 else 0)


def action_to_command(action: np.ndarray) -> np.ndarray:
    """Controller action (steer, throttle(+)/brake(-), signal) in [-1, 1]^3 -> (4,) CMD_FIELDS."""
    a = np.clip(np.asarray(action, np.float64), -1.0, 1.0)
    cmd = np.zeros(4)
    cmd[CMD["steer"]] = a[0]
    cmd[CMD["throttle"]] = max(a[1], 0.0)
    cmd[CMD["brake"]] = max(-a[1], 0.0)
    cmd[CMD["turn_signal"]] = float(np.clip(np.rint(a[2]), -1, 1))
    return cmd


def command_to_action(cmd: np.ndarray) -> np.ndarray:
    """Inverse of `action_to_command` (for demonstrations): throttle - brake on one axis."""
    c = np.asarray(cmd, np.float64)
    return np.clip(np.array([c[CMD["steer"]], c[CMD["throttle"]] - c[CMD["brake"]], c[CMD["turn_signal"]]]), -1, 1)


class WCSACController:
    """WCSAC tracking controller (eqs. 6, 7, 9): (steer, throttle/brake, signal) = pi_2(s-bar^c)."""

    kind = "wcsac"

    def __init__(self, policy=None, context: str = "none", params: WCSACControllerParams = WCSACControllerParams(),
                 dt: float = DT, latent_dim: int = 32):
        self.policy, self.context, self.p, self.dt = policy, context, params, dt
        self.obs_dim = len(CONTROLLER_FIELDS) + context_dim(context, latent_dim)
        self._plan_id = None
        self._frame: Optional[FrenetFrame] = None
        self._plan_dv: Optional[np.ndarray] = None
        self.last_obs: Optional[np.ndarray] = None
        self.last_errors = None
        self.breaker = StallBreaker(StallBreakerParams(stall_s=params.stall_s), dt)

    def reset(self, route: Optional[Route] = None) -> None:
        self._plan_id, self._frame, self._plan_dv = None, None, None
        self.last_obs, self.last_errors = None, None
        self.aeb_active = False
        self.breaker.reset(None if route is None else route.centerline,
                           [] if route is None else yield_zones(route))

    def _path(self, plan: PlannedTrajectory) -> FrenetFrame:
        if self._plan_id is not plan:
            self._frame = plan_frame(plan, self.p.min_path)
            self._plan_dv = np.gradient(plan.v, plan.times) if len(plan.v) > 1 else np.zeros(1)
            self._plan_id = plan
        return self._frame

    def state(self, t: float, ego: np.ndarray, plan: PlannedTrajectory, latent: np.ndarray,
              risk: RiskAssessment) -> np.ndarray:
        frame = self._path(plan)
        x, y, yaw, v = (float(ego[EGO[k]]) for k in ("x", "y", "yaw", "speed"))
        s, D, phi, D_pre, phi_pre = tracking_errors(frame, x, y, yaw, v, preview_s=self.p.preview_s)
        self.last_errors = (s, D, phi, D_pre, phi_pre)
        tq = t - plan.t0 + self.p.speed_preview
        v_ref = float(np.interp(tq, plan.times, plan.v))
        a_ref = float(np.interp(tq, plan.times, self._plan_dv)) if len(plan.v) > 1 else 0.0
        L = self.p.wheelbase
        kap = float(frame.curvature_at(s)) * L
        kap_pre = float(frame.curvature_at(s + max(v * self.p.preview_s, 3.0))) * L
        ttc = min(float(risk.first_conflict_time), 3.0) / 3.0
        md = min(float(risk.min_distance), 30.0) / 30.0
        base = np.array([
            v / V_SCALE, np.clip(D / 2.0, -5, 5), phi, np.clip(D_pre / 2.0, -5, 5), phi_pre, v_ref / V_SCALE,
            np.clip((v_ref - v) / 5.0, -3, 3), np.clip(a_ref / A_SCALE, -3, 3), np.clip(kap, -2, 2),
            np.clip(kap_pre, -2, 2), ego[EGO["steer"]] / MAX_STEER, min(float(risk.risk), 1.0), ttc, md,
            float(plan_turn_signal(plan)),
        ])
        return with_context("controller", base, latent, self.context, self.obs_dim)

    def step(self, t: float, ego: np.ndarray, plan: PlannedTrajectory, latent: np.ndarray,
             risk: RiskAssessment, action: Optional[np.ndarray] = None) -> np.ndarray:
        """Same contract as ControllerStage.step. `action` (training only) overrides the policy."""
        obs = self.state(t, ego, plan, latent, risk)
        self.last_obs = obs
        if action is None:
            if self.policy is None:
                raise RuntimeError("WCSACController has no policy (load weights or pass action=)")
            action = self.policy(obs)
        cmd = action_to_command(action)
        self.aeb_active = aeb_override(cmd, float(ego[EGO["speed"]]), float(risk.motion_conflict_time),
                                       self.p.aeb_time, self.p.aeb_margin)
        self.breaker.apply(cmd, t, ego, float(np.max(plan.v)), float(risk.motion_conflict_time), self.aeb_active)
        return cmd

    def brake(self) -> np.ndarray:
        """Full brake (stale inputs), as ControllerStage's node fallback."""
        from .types import safe_command

        return safe_command()


# ------------------------------------------------------------------------------------ flat policy
FLAT_FIELDS = ("v", "d", "phi", "d_pre", "phi_pre", "kappa", "kappa_pre", "steer", "progress",
               "remaining", "v_curve", "yield_dist", "in_yield_zone", "signal_left", "signal_right",
               "scenario_roundabout", "scenario_fiveway")


def flat_state(frame: FrenetFrame, route: Route, scenario: str, ego: np.ndarray, graph: Graph,
               v_curve: float, s_hint: Optional[float]) -> (np.ndarray, float):
    """Observation of the `flat-sac` ablation: ego state on its route (like s^p and s^c, but w.r.t.
    the route centre line) + nearest-neighbour features (the `mlp` context). Returns (obs, s)."""
    x, y, yaw, v = (float(ego[EGO[k]]) for k in ("x", "y", "yaw", "speed"))
    s, d, phi, d_pre, phi_pre = tracking_errors(frame, x, y, yaw, v, preview_s=1.0, s_hint=s_hint)
    L = frame.length
    yd, inside = yield_features(yield_zones(route), s, 50.0)
    sc = np.zeros(2)
    sc[SCENARIO_INDEX[scenario]] = 1.0
    base = np.array([
        v / V_SCALE, np.clip(d / 2.0, -5, 5), phi, np.clip(d_pre / 2.0, -5, 5), phi_pre,
        np.clip(float(frame.curvature_at(s)) * 5.0, -2, 2),
        np.clip(float(frame.curvature_at(s + max(v, 3.0))) * 5.0, -2, 2), ego[EGO["steer"]] / MAX_STEER,
        s / max(L, 1.0), (L - s) / 100.0, v_curve / V_SCALE, yd, inside, float(route.turn > 0),
        float(route.turn < 0), *sc,
    ])
    return np.concatenate([base, neighbour_features(graph)]).astype(np.float32), s


FLAT_OBS_DIM = len(FLAT_FIELDS) + MLP_K * MLP_OBJ_FEATS


# ------------------------------------------------------------------------------------ loading
@dataclass
class HrlConfig:
    """The files one learned stack runs on, resolved once for the in-process stack and the graph."""
    planner_weights: Path
    controller_weights: Path
    controller_context: str
    stgat_weights: Optional[Path]   # None: no ST-GAT in this stack


def matching_stgat_weights(want: Optional[str], given=None) -> Optional[Path]:
    """The ST-GAT weights whose c_t a policy was trained on (sha256 `want`): `given` if passed, else
    weights/hrl_stgat_context.pt (shipped with the planner) when its sha256 matches, else the
    committed default; raises when the chosen file's sha256 differs from the policy's record."""
    from ..utils import sha256_file
    from .stgat import DEFAULT_WEIGHTS

    if want is None:
        return Path(given) if given else None
    if given is None:
        own = WEIGHTS_DIR / "hrl_stgat_context.pt"
        given = own if own.is_file() and sha256_file(own) == want else None
    have = sha256_file(given or DEFAULT_WEIGHTS) if Path(given or DEFAULT_WEIGHTS).is_file() else None
    if have != want:
        raise HRLWeightsError(
            f"the policy was trained on the c_t of ST-GAT weights {want[:12]}..., but the available "
            f"ST-GAT weights are {str(have)[:12]}...: retrain it (stgat-hrl train ... --context stgat "
            f"--prediction stgat) or pass the matching stgat_weights")
    return Path(given or DEFAULT_WEIGHTS)


def resolve_hrl(scenario: str, context: str = "stgat", prediction: Optional[str] = None, planner_weights=None,
                controller_weights=None, stgat_weights=None, controller_context: Optional[str] = None) -> HrlConfig:
    """Which planner / controller / ST-GAT files a `context` stack uses in `scenario`: the planner
    defaults to weights/hrl_planner_<context>_<scenario|both>.pt; the controller is the one the
    planner was trained against (its manifest's controller_context); the ST-GAT file is the one
    whose sha256 the planner (or, failing that, the controller) records. One resolution for
    GatHrlStack and the launcher, so the graph runs the same files as the in-process stack."""
    if context not in CONTEXTS:
        raise ValueError(f"context must be one of {CONTEXTS}, got {context!r}")
    prediction = prediction or ("stgat" if context == "stgat" else "cv")
    pw = Path(planner_weights or default_weights("planner", context, scenario))
    pmeta = PolicyNet(pw, check_manifest=False).meta
    cctx = controller_context or pmeta.get("controller_context") or context
    cw = Path(controller_weights or default_weights("controller", cctx, scenario))
    sw = None
    if prediction == "stgat" or "stgat" in (context, cctx):
        want = pmeta.get("stgat_sha256") or PolicyNet(cw, check_manifest=False).meta.get("stgat_sha256")
        sw = matching_stgat_weights(want, stgat_weights)
    return HrlConfig(pw, cw, cctx, sw)


def _latent_dim(net: PolicyNet, fields: Sequence[str], context: str) -> int:
    return net.obs_dim - len(fields) if context == "stgat" else 32


def load_sac_planner(scenario: str, context: str = "stgat", weights=None, period: int = 5) -> SACPlanner:
    """A SACPlanner on trained weights (default weights/hrl_planner_<context>_<scenario|both>.pt)."""
    net = PolicyNet(weights or default_weights("planner", context, scenario),
                    expect={"stage": "planner", "context": context})
    planner = SACPlanner(net, context=context, scenario=scenario, period=period,
                         latent_dim=_latent_dim(net, PLANNER_FIELDS, context))
    if net.obs_dim != planner.obs_dim:
        raise HRLWeightsError(f"planner weights expect obs {net.obs_dim}, this planner builds {planner.obs_dim}")
    return planner


def load_wcsac_controller(context: str = "none", weights=None, scenario: str = "both",
                          params: Optional[WCSACControllerParams] = None) -> WCSACController:
    """A WCSACController on trained weights (default weights/hrl_controller_<context>_<scenario|both>.pt)."""
    net = PolicyNet(weights or default_weights("controller", context, scenario),
                    expect={"stage": "controller", "context": context})
    ctrl = WCSACController(net, context=context, params=params or WCSACControllerParams(),
                           latent_dim=_latent_dim(net, CONTROLLER_FIELDS, context))
    if net.obs_dim != ctrl.obs_dim:
        raise HRLWeightsError(f"controller weights expect obs {net.obs_dim}, this controller builds {ctrl.obs_dim}")
    return ctrl


# ------------------------------------------------------------------------------------ in-process
class GatHrlStack(ClassicalStack):
    """`gat-hrl` (context "stgat") and `hrl-mlp` (context "mlp") in-process policies: Perception ->
    Prediction -> SACPlanner -> Risk -> WCSACController, chained exactly like ClassicalStack.

    prediction: "stgat" for gat-hrl (the risk module and c_t both come from ST-GAT); hrl-mlp
    uses "cv" for the risk module (no ST-GAT anywhere). risk_prediction: the risk module's
    predictor when it should differ from `prediction` (e.g. "cv": c_t from ST-GAT, boxes from CV). Weights default to
    weights/hrl_{planner,controller}_<context>_{<scenario>|both}.pt. aeb_time [s]: the AEB shield (0 = off);
    stall_s [s]: the standoff release behind it (core.control.StallBreaker; 0 = off, needs the AEB).
    """

    def __init__(self, scenario: str = "roundabout", sensor: str = "front", context: str = "stgat",
                 prediction: Optional[str] = None, planner_period: int = 5, planner_weights=None,
                 controller_weights=None, stgat_weights=None, controller_context: Optional[str] = None,
                 risk_prediction: Optional[str] = None, aeb_time: float = 0.0,
                 memory_s: float = TRACK_MEMORY_S, stall_s: float = 0.0, fov_deg: float = FRONT_FOV_DEG):
        prediction = prediction or ("stgat" if context == "stgat" else "cv")
        self.name = {"stgat": "gat-hrl", "mlp": "hrl-mlp"}.get(context, f"hrl-{context}")
        self.scenario = scenario
        cfg = resolve_hrl(scenario, context, prediction=prediction, planner_weights=planner_weights,
                          controller_weights=controller_weights, stgat_weights=stgat_weights,
                          controller_context=controller_context)
        self.stgat_weights = cfg.stgat_weights
        self.perception = PerceptionStage(sensor=sensor, memory_s=memory_s, fov_deg=fov_deg)
        self.prediction = PredictionStage(prediction, weights=cfg.stgat_weights)
        # the risk module's predictor (default: the same one); "cv" with prediction "stgat" keeps c_t
        # from ST-GAT but checks the plan against constant-velocity boxes
        self.risk_prediction = risk_prediction or prediction
        self._risk_pred = (None if self.risk_prediction == prediction
                           else PredictionStage(self.risk_prediction, weights=cfg.stgat_weights))
        self.context, self.controller_context = context, cfg.controller_context
        self.planner = load_sac_planner(scenario, context, cfg.planner_weights, period=planner_period)
        self.risk = RiskStage(motion_check=aeb_time > 0)
        self.controller = load_wcsac_controller(cfg.controller_context, cfg.controller_weights, scenario,
                                                WCSACControllerParams(aeb_time=aeb_time, stall_s=stall_s))

    # reset(): ClassicalStack's, the same five stages in the same order (own __init__ builds them)

    def act(self, obs: Observation) -> np.ndarray:
        graph = self.perception.step(obs)
        pred = self.prediction.step(graph)
        c_p = context_vector(self.context, graph, pred)
        plan = self.planner.step(obs.t, obs.ego, c_p)
        risk = self.risk.step(plan, pred if self._risk_pred is None else self._risk_pred.step(graph), obs.ego, graph)
        c_c = c_p if self.controller_context == self.context else context_vector(self.controller_context, graph, pred)
        return self.controller.step(obs.t, obs.ego, plan, c_c, risk)


class FlatSacDriver:
    """`flat-sac` ablation: one SAC policy from observations (ego state on the route + nearest
    neighbours, through the same sensor rig) straight to the low-level command; no hierarchy."""

    name = "flat-sac"

    def __init__(self, scenario: str = "roundabout", sensor: str = "front", weights=None, aeb_time: float = 0.0,
                 aeb_margin: float = WCSACControllerParams.aeb_margin, memory_s: float = TRACK_MEMORY_S,
                 fov_deg: float = FRONT_FOV_DEG):
        self.scenario = scenario
        self.aeb_time, self.aeb_margin = float(aeb_time), float(aeb_margin)
        self.perception = PerceptionStage(sensor=sensor, memory_s=memory_s, fov_deg=fov_deg)
        self.net = PolicyNet(weights or default_weights("flat", "mlp", scenario), expect={"stage": "flat"})
        if self.net.obs_dim != FLAT_OBS_DIM:
            raise HRLWeightsError(f"flat weights expect obs {self.net.obs_dim}, need {FLAT_OBS_DIM}")
        self._rule = PlannerStage("rule", period=1)

    def reset(self, route: Route, seed: int = 0) -> None:
        self.route, self.frame = route, FrenetFrame(route.centerline)
        self.perception.reset()
        self._rule.reset(route)
        self._s = None

    def observe(self, obs: Observation) -> np.ndarray:
        graph = self._graph = self.perception.step(obs)
        s_guess, _ = self.frame.to_frenet(obs.ego[[EGO["x"], EGO["y"]]], s_hint=self._s)
        o, self._s = flat_state(self.frame, self.route, self.scenario, obs.ego, graph,
                                self._rule.target_speed(float(s_guess)), self._s)
        return o

    def act(self, obs: Observation) -> np.ndarray:
        cmd = action_to_command(self.net(self.observe(obs)))
        if self.aeb_time > 0:
            aeb_override(cmd, float(obs.ego[EGO["speed"]]), aeb_conflict_time(obs.ego, self._graph),
                         self.aeb_time, self.aeb_margin)
        return cmd
