"""PlannerStage: the rule-based Frenet path planner (the classical baseline beside SAC)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..frenet import FrenetFrame, RouteFollower
from ..geometry import wrap_angle
from ..types import DT, EGO, Route
from .blocked import plan_manoeuvre
from .trajectory import PlannedTrajectory, generate_trajectory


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
    The SAC planner (core.planning.sac_planner) plugs in behind the same `step`."""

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
        self.follow: Optional[RouteFollower] = None
        self.passer = None     # core.planning.blocked.BlockedLanePass, or None (the route lane only)

    def reset(self, route: Route) -> None:
        self.route, self.follow = route, RouteFollower(route.centerline)
        self.frame = self.follow.frame
        self._plan, self._k = None, 0
        if self.passer is not None:
            self.passer.reset(route, self.frame)

    def target_speed(self, s: float) -> float:
        ss = np.linspace(s, s + self.p.preview, 12)
        kappa = float(np.max(np.abs(self.frame.curvature_at(ss))))
        return float(min(self.route.speed_limit, np.sqrt(self.p.lat_accel_max / max(kappa, 1e-4))))

    def step(self, t: float, ego: np.ndarray, latent: np.ndarray, graph=None) -> PlannedTrajectory:
        """The plan for frame t; `graph` (the perceived one) feeds the blocked-lane pass, if any."""
        if self.route is None:
            raise RuntimeError("PlannerStage.step before reset(route)")
        replan = self._plan is None or self._k % self.period == 0
        self._k += 1
        if not replan:
            return self._plan
        s, d = self.follow.sd(ego[[EGO["x"], EGO["y"]]])
        heading_err = float(wrap_angle(ego[EGO["yaw"]] - self.frame.heading_at(s)))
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
        d_end, v_target = self.p.d_end, self.target_speed(s)
        if self.passer is not None:
            d_end, v_target = self.passer.adjust(t, s, d, graph, d_end, v_target) or (d_end, v_target)
        self._plan = generate_trajectory(
            self.frame, t0=t, s0=s, d0=d0, d_dot0=d_dot0, v0=v,
            d_end=d_end, v_target=v_target, horizon=self.p.horizon, dt=self.dt, manoeuvre=plan_manoeuvre(self.passer))
        return self._plan
