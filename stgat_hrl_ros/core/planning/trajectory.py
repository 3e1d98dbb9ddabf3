"""Frenet trajectory generator for the path planner (paper III-B: a_t^p = (lateral end point, target speed)).

Given the ego's Frenet state on its route and the planner action (d_end [m], v_target [m/s]):

* lateral:  quintic d(t) from (d0, d_dot0, d_ddot0) to (d_end, 0, 0) over T_lat (default: the
  horizon), held at d_end afterwards. Quintic = minimum-jerk between those boundary conditions.
* longitudinal: cubic speed profile v(t) (a quartic s(t), as in Werling et al.) from (v0, a0) to
  (v_target, 0) over the shortest duration T_v (searched on the dt grid) whose acceleration stays
  in [-b_max, a_max] and jerk in [-j_max, j_max]; v = v_target afterwards. If v_target is not
  reachable within the horizon under those bounds, the plan ends short of it (honest, not clipped).
  v is clamped at >= 0 (no reversing); s(t) integrates the clamped v.
* Cartesian: (x, y) = FrenetFrame.to_cartesian(s, d); yaw = heading(s) + atan2(d_dot, (1 - kappa d) s_dot).

A car cannot move sideways on the spot: the lateral change is limited to
|d_end - d0| <= max_lat_slope * (distance travelled during T_lat), so a plan from standstill keeps
d (almost) constant instead of producing a sideways path (documented deviation from a pure d(t)).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..frenet import FrenetFrame
from ..geometry import wrap_angle


@dataclass(frozen=True)
class TrajectoryParams:
    a_max: float = 2.5          # [m/s^2] max acceleration of the speed profile
    b_max: float = 4.0          # [m/s^2] max deceleration (positive number)
    j_max: float = 4.0          # [m/s^3] max |jerk|
    max_lat_slope: float = 0.5  # [-] |delta d| / distance travelled, bounds lateral moves at low speed
    t_v_max: float = 30.0       # [s] longest speed-transition duration searched
    substeps: int = 10          # [-] integration substeps per dt for s(t)

    def __post_init__(self):
        for name in ("a_max", "b_max", "j_max", "max_lat_slope", "t_v_max"):
            val = getattr(self, name)
            if not (np.isfinite(val) and val > 0):
                raise ValueError(f"TrajectoryParams.{name} must be > 0, got {val}")
        if int(self.substeps) < 1:
            raise ValueError(f"TrajectoryParams.substeps must be >= 1, got {self.substeps}")


# What a plan is for: "route" follows the route lane (the planner's own choice); "pass" is shaped by
# core.planning.blocked while it passes a vehicle that blocks the route lane (moving over, beside it,
# back), which the WCSAC controller hands to the classical tracker; "hold" is capped by it to stop
# the room a pass needs behind a vehicle that may block the lane, which the WCSAC controller drives
# no faster than the classical tracker would (core.control.wcsac_controller)
MANOEUVRES = ("route", "pass", "hold")


@dataclass
class PlannedTrajectory:
    """Time-stamped reference trajectory in the map frame.

    t0: [s] absolute time of the first sample.  times: (K,) [s] relative to t0, times[0] = 0.
    xy: (K, 2) [m].  yaw: (K,) [rad].  v: (K,) [m/s] >= 0.
    s, d: (K,) [m] Frenet coordinates along the route (None when decoded from a ROS Path).
    a: (K,) [m/s^2] longitudinal acceleration (None when unknown).
    manoeuvre: one of MANOEUVRES.
    """
    t0: float
    times: np.ndarray
    xy: np.ndarray
    yaw: np.ndarray
    v: np.ndarray
    s: Optional[np.ndarray] = None
    d: Optional[np.ndarray] = None
    a: Optional[np.ndarray] = None
    manoeuvre: str = "route"

    def __post_init__(self):
        if self.manoeuvre not in MANOEUVRES:
            raise ValueError(f"manoeuvre must be one of {MANOEUVRES}, got {self.manoeuvre!r}")
        K = np.shape(self.times)[0] if np.ndim(self.times) == 1 else -1
        if K < 1:
            raise ValueError(f"times must be (K>=1,), got shape {np.shape(self.times)}")
        if np.shape(self.xy) != (K, 2):
            raise ValueError(f"xy must be ({K}, 2), got {np.shape(self.xy)}")
        for name in ("yaw", "v", "s", "d", "a"):
            val = getattr(self, name)
            if val is not None and np.shape(val) != (K,):
                raise ValueError(f"{name} must be ({K},), got {np.shape(val)}")

    @property
    def horizon(self) -> float:
        """[s] duration covered."""
        return float(self.times[-1] - self.times[0])

    def poses(self) -> np.ndarray:
        """(K, 3) [x, y, yaw]."""
        return np.column_stack([self.xy, self.yaw])


def quintic_coefficients(d0: float, d_dot0: float, d_ddot0: float, d_end: float, T: float) -> np.ndarray:
    """Coefficients c[0..5] of d(t) = sum c_i t^i with d(0)=d0, d'(0)=d_dot0, d''(0)=d_ddot0,
    d(T)=d_end, d'(T)=d''(T)=0."""
    if not (T > 0):
        raise ValueError(f"quintic duration T must be > 0, got {T}")
    c0, c1, c2 = d0, d_dot0, d_ddot0 / 2.0
    h = d_end - (c0 + c1 * T + c2 * T * T)    # remaining position
    dv = -(c1 + 2.0 * c2 * T)                 # remaining velocity
    da = -2.0 * c2                            # remaining acceleration
    c3 = (10.0 * h - 4.0 * dv * T + 0.5 * da * T ** 2) / T ** 3
    c4 = (-15.0 * h + 7.0 * dv * T - da * T ** 2) / T ** 4
    c5 = (6.0 * h - 3.0 * dv * T + 0.5 * da * T ** 2) / T ** 5
    return np.array([c0, c1, c2, c3, c4, c5])


def _poly(c: np.ndarray, t: np.ndarray, deriv: int = 0) -> np.ndarray:
    return np.polyval(np.polyder(c[::-1], deriv) if deriv else c[::-1], t)


def _speed_cubic(v0: float, a0: float, vt: float, Tv: np.ndarray):
    """c2, c3 of v(t) = v0 + a0 t + c2 t^2 + c3 t^3 reaching (vt, a=0) at Tv (vectorised over Tv)."""
    delta = vt - v0 - a0 * Tv
    c3 = (-a0 * Tv - 2.0 * delta) / Tv ** 3
    c2 = (3.0 * delta + a0 * Tv) / Tv ** 2
    return c2, c3


def speed_profile_duration(v0: float, a0: float, v_target: float, p: TrajectoryParams, dt: float) -> float:
    """Shortest T_v on the dt grid whose cubic speed profile respects p's accel/jerk bounds [s]."""
    Tv = dt * np.arange(1, int(np.ceil(p.t_v_max / dt)) + 1)
    c2, c3 = _speed_cubic(v0, a0, v_target, Tv)
    # acceleration a(t) = a0 + 2 c2 t + 3 c3 t^2: extrema at the ends (a0, 0) and the vertex
    with np.errstate(divide="ignore", invalid="ignore"):
        tv = np.where(c3 != 0, -c2 / (3.0 * c3), -1.0)
    inner = (tv > 0) & (tv < Tv)
    a_vert = np.where(inner, a0 + 2.0 * c2 * tv + 3.0 * c3 * tv ** 2, a0)
    a_hi, a_lo = max(p.a_max, a0), min(-p.b_max, a0)  # an a0 already outside the bounds is tolerated
    j0, j1 = 2.0 * c2, 2.0 * c2 + 6.0 * c3 * Tv
    ok = (a_vert <= a_hi + 1e-9) & (a_vert >= a_lo - 1e-9) & (np.maximum(np.abs(j0), np.abs(j1)) <= p.j_max + 1e-9)
    return float(Tv[np.argmax(ok)] if ok.any() else Tv[-1])


def generate_trajectory(
    frame: FrenetFrame,
    t0: float,
    s0: float,
    d0: float,
    v0: float,
    d_end: float,
    v_target: float,
    d_dot0: float = 0.0,
    d_ddot0: float = 0.0,
    a0: float = 0.0,
    horizon: float = 3.0,
    dt: float = 0.1,
    T_lat: Optional[float] = None,
    params: Optional[TrajectoryParams] = None,
    manoeuvre: str = "route",
) -> PlannedTrajectory:
    """Frenet plan sampled at t0 + k dt, k = 0..round(horizon/dt) (module docstring).

    frame: the route's FrenetFrame.  s0, d0 [m]; v0 [m/s] >= 0; d_dot0 [m/s], d_ddot0 [m/s^2]:
    lateral rate/accel; a0 [m/s^2] longitudinal accel.  d_end [m] lateral end point (left +);
    v_target [m/s] >= 0.  horizon [s], dt [s].  T_lat [s]: lateral manoeuvre duration (default
    horizon).  manoeuvre: what the plan is for (MANOEUVRES), carried by the plan.
    """
    p = params or TrajectoryParams()
    vals = dict(t0=t0, s0=s0, d0=d0, v0=v0, d_end=d_end, v_target=v_target, d_dot0=d_dot0,
                d_ddot0=d_ddot0, a0=a0, horizon=horizon, dt=dt)
    for name, val in vals.items():
        if not np.isfinite(val):
            raise ValueError(f"{name} must be finite, got {val}")
    if -1e-6 <= v0 < 0.0:  # float noise from an odometry speed of zero
        v0 = 0.0
    if v0 < 0 or v_target < 0:
        raise ValueError(f"v0 and v_target must be >= 0 (no reversing), got v0={v0}, v_target={v_target}")
    if not (dt > 0 and horizon >= dt):
        raise ValueError(f"need dt > 0 and horizon >= dt, got dt={dt}, horizon={horizon}")
    T_lat = float(horizon if T_lat is None else T_lat)
    if not (np.isfinite(T_lat) and T_lat > 0):
        raise ValueError(f"T_lat must be > 0, got {T_lat}")

    K = int(round(horizon / dt)) + 1
    times = dt * np.arange(K)

    # ---- longitudinal: cubic v(t) to (v_target, 0) over T_v, then constant; s by integration
    Tv = speed_profile_duration(v0, a0, v_target, p, dt)
    c2, c3 = _speed_cubic(v0, a0, v_target, np.float64(Tv))
    n_sub = int(p.substeps)
    tf = np.linspace(0.0, times[-1], (K - 1) * n_sub + 1)
    tcl = np.minimum(tf, Tv)
    vf = np.where(tf < Tv, v0 + a0 * tcl + c2 * tcl ** 2 + c3 * tcl ** 3, v_target)
    af = np.where(tf < Tv, a0 + 2.0 * c2 * tcl + 3.0 * c3 * tcl ** 2, 0.0)
    stopped = vf <= 0.0
    vf = np.where(stopped, 0.0, vf)
    af = np.where(stopped, 0.0, af)
    sf = s0 + np.concatenate([[0.0], np.cumsum(0.5 * (vf[1:] + vf[:-1]) * np.diff(tf))])
    v, a, s = vf[::n_sub], af[::n_sub], sf[::n_sub]

    # ---- lateral: quintic d(t), lateral change bounded by the distance travelled
    travel = float(np.interp(min(T_lat, times[-1]), tf, sf) - s0)
    if T_lat > times[-1]:  # beyond the horizon the plan's final speed continues
        travel += (T_lat - times[-1]) * float(vf[-1])
    max_dd = p.max_lat_slope * travel
    d_goal = d0 + float(np.clip(d_end - d0, -max_dd, max_dd))
    c = quintic_coefficients(d0, d_dot0, d_ddot0, d_goal, T_lat)
    tl = np.minimum(times, T_lat)
    d = _poly(c, tl)
    d_dot = np.where(times < T_lat, _poly(c, tl, 1), 0.0)

    # ---- Cartesian
    xy = frame.to_cartesian(s, d)
    kappa = frame.curvature_at(s)
    s_dot = v * (1.0 - kappa * d)
    moving = np.hypot(s_dot, d_dot) > 1e-6   # at standstill the heading is the reference heading
    dyaw = np.where(moving, np.arctan2(d_dot, np.where(moving, s_dot, 1.0)), 0.0)
    yaw = wrap_angle(frame.heading_at(s) + dyaw)
    return PlannedTrajectory(t0=float(t0), times=times, xy=xy, yaw=yaw, v=v, s=s, d=d, a=a, manoeuvre=manoeuvre)
