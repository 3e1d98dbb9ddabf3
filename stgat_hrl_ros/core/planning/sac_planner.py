"""The SAC path planner of GAT-HRL (paper III-B, eqs. 5, 7, 8) in the Frenet frame of the route.

    SACPlanner.step(t, ego, latent) -> PlannedTrajectory      (like planning.rule.PlannerStage)

State s^p (eq. 5, every component O(1); names in PLANNER_FIELDS):
    [x^s, y^d, v, a, phi, v^1 (left), v^2 (right), v^3 (route id)]
    + additions from the route (the navigation instruction every driver gets): remaining
    distance, curve speed limit ahead, distance to / inside the next conflict zone where the ego
    must yield, scenario one-hot
s-bar = concat(s^p, c_t)  (eq. 7; c_t from core.prediction.context)

Action a^p = (v^d, v^s) in [-1, 1]^2 (tanh-squashed): lateral end point d_end = a0 * lane_width
[m] (left +), target speed v_target = (a1 + 1) / 2 * v_max [m/s] -> planning.trajectory.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..frenet import FrenetFrame, RouteFollower
from ..geometry import wrap_angle
from ..prediction.context import context_dim, with_context
from ..types import A_SCALE, DT, EGO, SCENARIO_INDEX, V_SCALE, Route
from .blocked import plan_manoeuvre
from .rule import PlannerStage, RulePlannerParams
from .trajectory import PlannedTrajectory, generate_trajectory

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


# the paper's mapless planner state (eq. 5 exactly): the route's Frenet frame and its id stay (the
# paper plans in the Frenet frame of a route), nothing of the map's conflict zones, priorities or
# curvature; the junction's structure must come from c_t
MAPLESS_PLANNER_FIELDS = ("progress", "d", "v", "a", "phi", "signal_left", "signal_right", "route_id")
PLANNER_STATES = {"map": PLANNER_FIELDS, "mapless": MAPLESS_PLANNER_FIELDS}

PLANNER_ACT_DIM = 2


def field_index(fields, all_fields, stage: str) -> np.ndarray:
    """Positions of `fields` in `all_fields` (the order a state vector is assembled in)."""
    unknown = [f for f in fields if f not in all_fields]
    if unknown:
        raise ValueError(f"{stage} state fields {unknown} unknown; known: {', '.join(all_fields)}")
    return np.array([all_fields.index(f) for f in fields], dtype=np.int64)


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
                 params: SACPlannerParams = SACPlannerParams(), dt: float = DT, latent_dim: int = 32,
                 fields=PLANNER_FIELDS):
        if period < 1:
            raise ValueError(f"planner period must be >= 1 frame, got {period}")
        if scenario not in SCENARIO_INDEX:
            raise ValueError(f"scenario must be one of {tuple(SCENARIO_INDEX)}, got {scenario!r}")
        self.policy, self.context, self.scenario = policy, context, scenario
        self.period, self.p, self.dt = period, params, dt
        self.fields = tuple(fields)   # the state's components (PLANNER_STATES), recorded in the weights
        self._idx = field_index(self.fields, PLANNER_FIELDS, "planner")
        self.obs_dim = len(self.fields) + context_dim(context, latent_dim)
        self._rule = PlannerStage("rule", period=1, params=RulePlannerParams(horizon=params.horizon,
                                  lat_accel_max=params.lat_accel_max, preview=params.preview), dt=dt)
        self.route: Optional[Route] = None
        self.frame: Optional[FrenetFrame] = None
        self._plan: Optional[PlannedTrajectory] = None
        self._k = 0
        self.follow: Optional[RouteFollower] = None
        self.last_obs: Optional[np.ndarray] = None
        self.last_action: Optional[np.ndarray] = None
        self.passer = None     # core.planning.blocked.BlockedLanePass, or None (the policy alone)

    def reset(self, route: Route) -> None:
        self.route, self.follow = route, RouteFollower(route.centerline)
        self.frame = self.follow.frame
        if self.passer is not None:
            self.passer.reset(route, self.frame)
        self._rule.reset(route)
        self._yield = yield_zones(route)
        self._plan, self._k = None, 0
        self.last_obs, self.last_action = None, None

    @property
    def v_max(self) -> float:
        return float(self.route.speed_limit)

    def state(self, ego: np.ndarray, latent: np.ndarray) -> np.ndarray:
        """s-bar^p (eq. 7) for the ego now."""
        s, d = self.follow.sd(ego[[EGO["x"], EGO["y"]]])
        yaw = float(ego[EGO["yaw"]])
        phi = float(wrap_angle(yaw - self.frame.heading_at(s)))
        a_lon = float(ego[EGO["ax"]] * np.cos(yaw) + ego[EGO["ay"]] * np.sin(yaw))
        L = self.frame.length
        yd, inside = yield_features(self._yield, s, self.p.yield_range)
        sc = np.zeros(2)
        sc[SCENARIO_INDEX[self.scenario]] = 1.0
        full = np.array([
            s / max(L, 1.0), (L - s) / 100.0, d / self.route.lane_width, ego[EGO["speed"]] / V_SCALE,
            np.clip(a_lon / A_SCALE, -3, 3), phi, float(self.route.turn > 0), float(self.route.turn < 0),
            self.route.route_id / 25.0, self._rule.target_speed(s) / V_SCALE, min(yd, 1.0), inside, *sc,
        ])
        return with_context("planner", full[self._idx], latent, self.context, self.obs_dim)

    def action_to_targets(self, action: np.ndarray):
        """policy action in [-1, 1]^2 -> (d_end [m], v_target [m/s])."""
        a = np.clip(np.asarray(action, np.float64), -1.0, 1.0)
        return float(a[0] * self.route.lane_width), float(0.5 * (a[1] + 1.0) * self.v_max)

    def targets_to_action(self, d_end: float, v_target: float) -> np.ndarray:
        return np.clip(np.array([d_end / self.route.lane_width, 2.0 * v_target / self.v_max - 1.0]), -1, 1)

    def rule_action(self, ego: np.ndarray) -> np.ndarray:
        """The rule-based planner's choice (d_end = 0, curve-limited speed) as a policy action:
        the demonstration used to initialise the SAC planner."""
        return self.targets_to_action(0.0, self._rule.target_speed(self.follow.s(ego[[EGO["x"], EGO["y"]]])))

    def plan_from_action(self, t: float, ego: np.ndarray, action: np.ndarray,
                         manoeuvre: str = "route") -> PlannedTrajectory:
        """generate_trajectory from the ego's Frenet state with the action's (d_end, v_target)."""
        s, d = self.follow.sd(ego[[EGO["x"], EGO["y"]]])
        phi = float(wrap_angle(ego[EGO["yaw"]] - self.frame.heading_at(s)))
        v = float(ego[EGO["speed"]])
        d_end, v_target = self.action_to_targets(action)
        return generate_trajectory(self.frame, t0=t, s0=s, d0=d, d_dot0=v * np.sin(phi), v0=v,
                                   d_end=d_end, v_target=v_target, horizon=self.p.horizon, dt=self.dt,
                                   manoeuvre=manoeuvre)

    def needs_replan(self) -> bool:
        """True when the next `step` computes a new plan (every `period` frames)."""
        return self._plan is None or self._k % self.period == 0

    def step(self, t: float, ego: np.ndarray, latent: np.ndarray, action: Optional[np.ndarray] = None,
             graph=None) -> PlannedTrajectory:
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
        if self.passer is not None:
            action = self._pass_blocked(t, ego, action, graph)
        self._plan = self.plan_from_action(t, ego, action, manoeuvre=plan_manoeuvre(self.passer))
        return self._plan

    def _pass_blocked(self, t: float, ego: np.ndarray, action: np.ndarray, graph) -> np.ndarray:
        """The action with the blocked-lane pass's lateral end point and speed cap (core.planning.blocked)."""
        s, d = self.follow.sd(ego[[EGO["x"], EGO["y"]]])
        targets = self.passer.adjust(t, s, d, graph, *self.action_to_targets(action))
        return action if targets is None else self.targets_to_action(*targets)
