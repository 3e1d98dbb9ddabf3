"""Classical tracking control: Stanley lateral law + PI speed loop, and the eq. 6 tracking errors.

The Stanley/PID tracker is the classical counterpart of the WCSAC controller (same inputs, same
command layout). `tracking_errors` is the one place that computes eq. 6's
(D_ego, phi_ego, D_pre, phi_pre), used by both the WCSAC state and the rewards.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from .frenet import FrenetFrame, wrap_angle
from .types import CMD, EGO, MAX_ACCEL, MAX_BRAKE, MAX_STEER

WHEELBASE = 5.0  # [m] highway-env's kinematic bicycle uses the vehicle length as wheelbase
A_LAUNCH = 1.0   # [m/s^2] least acceleration the AEB assumes (a car at rest may be about to pull away):
                 #     core.stack.motion_poses' floor, and the StallBreaker's creep


@dataclass
class StanleyParams:
    k: float = 1.2             # [1/s] cross-track gain
    k_soft: float = 2.0        # [m/s] softening speed so the law stays bounded at standstill
    k_heading: float = 1.0     # [-] heading-error gain
    k_curv: float = 1.0        # [-] curvature feed-forward gain


@dataclass
class SpeedParams:
    kp: float = 1.2            # [1/s] proportional gain (accel per m/s of error)
    ki: float = 0.1            # [1/s^2]
    i_limit: float = 2.0       # [m/s^2] anti-windup clamp of the integral term
    hold_brake: float = 0.3    # [-] brake applied when stopping with v_ref ~ 0 (no creeping)


def tracking_errors(frame: FrenetFrame, x: float, y: float, yaw: float, speed: float,
                    preview_s: float = 1.0, s_hint=None) -> Tuple[float, float, float, float, float]:
    """Eq. 6 tracking errors w.r.t. a reference line.

    Returns (s [m], D_ego [m], phi_ego [rad], D_pre [m], phi_pre [rad]): lateral distance and
    heading error now, and at the preview point where the ego will be after `preview_s` [s] if it
    holds heading and speed (at least 3 m ahead so the preview is informative at low speed).
    """
    s, d = frame.to_frenet(np.array([x, y]), s_hint=s_hint)
    s, d = float(s), float(d)
    phi = float(wrap_angle(yaw - frame.heading_at(s)))
    ahead = max(speed * preview_s, 3.0)
    px, py = x + ahead * np.cos(yaw), y + ahead * np.sin(yaw)
    s_p, d_p = frame.to_frenet(np.array([px, py]), s_hint=s)
    phi_p = float(wrap_angle(yaw - frame.heading_at(float(s_p))))
    return s, d, phi, float(d_p), phi_p


def stanley_steer(frame: FrenetFrame, ego: np.ndarray, params: StanleyParams, d_offset: float = 0.0,
                  s_hint=None) -> Tuple[float, float]:
    """Stanley-type steering angle [rad] to track the line shifted by d_offset [m] (left +).

    highway-env's kinematic bicycle is referenced at the centre of gravity, so the law is too:
    cross-track error e of the CG, heading error against the course angle yaw + beta
    (beta = atan(tan(steer)/2), the slip angle of the last command), plus the exact steady-state
    feed-forward for curvature kappa: tan(delta) = 2 tan(asin(L kappa / 2)). Referencing the bare
    yaw or the front axle instead leaves ~0.7 m of steady offset on a 30 m radius.
    Returns (steer, s).
    """
    x, y, yaw, v = ego[EGO["x"]], ego[EGO["y"]], ego[EGO["yaw"]], ego[EGO["speed"]]
    course = yaw + np.arctan(0.5 * np.tan(ego[EGO["steer"]]))
    s, d = frame.to_frenet(np.array([x, y]), s_hint=s_hint)
    s, d = float(s), float(d)
    e = d - d_offset
    heading_err = float(wrap_angle(frame.heading_at(s) - course))
    kappa = float(frame.curvature_at(s))
    sin_beta = np.clip(0.5 * WHEELBASE * kappa, -0.95, 0.95)
    feed_forward = np.arctan(2.0 * np.tan(np.arcsin(sin_beta)))
    steer = (params.k_heading * heading_err + np.arctan2(-params.k * e, v + params.k_soft)
             + params.k_curv * feed_forward)
    return float(np.clip(steer, -MAX_STEER, MAX_STEER)), s


class SpeedController:
    """PI speed loop with feed-forward acceleration; splits the demand into throttle / brake."""

    def __init__(self, params: SpeedParams = SpeedParams(), dt: float = 0.1):
        self.p = params
        self.dt = dt
        self._i = 0.0

    def reset(self) -> None:
        self._i = 0.0

    def accel_command(self, v: float, v_ref: float, a_ff: float = 0.0) -> float:
        """Desired acceleration [m/s^2] for speed v -> v_ref [m/s]."""
        err = v_ref - v
        self._i = float(np.clip(self._i + self.p.ki * err * self.dt, -self.p.i_limit, self.p.i_limit))
        return self.p.kp * err + self._i + a_ff

    def pedals(self, a_des: float, v: float, v_ref: float) -> Tuple[float, float]:
        """(throttle [0,1], brake [0,1]) realising a_des; holds the brake at a standstill target."""
        if v_ref < 0.1 and v < 0.5:
            self._i = 0.0
            return 0.0, max(self.p.hold_brake, min(1.0, -a_des / MAX_BRAKE))
        if a_des >= 0.0:
            return float(min(1.0, a_des / MAX_ACCEL)), 0.0
        return 0.0, float(min(1.0, -a_des / MAX_BRAKE))


def stop_short_accel(v: float, t_conflict: float, margin: float) -> float:
    """Deceleration [m/s^2] (<= 0) that stops `margin` [m] short of where the plan, driven at the
    current speed v [m/s], meets a predicted box in t_conflict [s]; full brake if that point is
    already (almost) reached. The risk brake of the classical tracker and the AEB shield of the
    learned controller (core/hrl.py)."""
    dist = v * t_conflict - margin
    return -MAX_BRAKE if dist <= 0.5 else -min(MAX_BRAKE, v * v / (2.0 * dist))


def aeb_override(cmd: np.ndarray, v: float, t_hit: float, aeb_time: float, margin: float) -> bool:
    """AEB shield for a learned driver (a safety layer, cf. Dalal et al. 2018 / shielding): when
    the ego's current motion meets a predicted box in t_hit < aeb_time [s], the command's steering
    is kept and its pedals become the stop-short brake (in place). Returns whether it acted."""
    if not (aeb_time > 0 and t_hit < aeb_time):
        return False
    a = stop_short_accel(v, t_hit, margin)
    cmd[CMD["throttle"]] = 0.0
    cmd[CMD["brake"]] = max(float(cmd[CMD["brake"]]), min(1.0, -a / MAX_BRAKE))
    return True


@dataclass
class StallBreakerParams:
    stall_s: float = 0.0       # [s] at rest (< STALL_V) this long before a release; 0 = off
    hold_s: float = 3.0        # [s] longest creep per release
    v_creep: float = 3.0       # [m/s] the creep ends at this speed (the driver has the car again)
    approach_m: float = 30.0   # [m] never released this close before a yield zone: waiting there is the rule
    a_creep: float = A_LAUNCH  # [m/s^2] creep acceleration = the launch the AEB's motion check assumes

    def __post_init__(self):
        for name in ("stall_s", "hold_s", "v_creep", "approach_m", "a_creep"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a finite value >= 0, got {v!r}")
        if self.a_creep > MAX_ACCEL:
            raise ValueError(f"a_creep must be <= MAX_ACCEL ({MAX_ACCEL} m/s^2), got {self.a_creep!r}")


class StallBreaker:
    """Standoff release for a learned driver behind the AEB shield (section "Deadlocks" of the
    README). A standoff: the ego stands (< STALL_V) for `stall_s` although its plan asks to move
    (max plan speed >= PLAN_GO_V), the AEB is quiet and the ego's launch motion (motion_poses: the
    AEB's view) meets no predicted or constant-velocity box in the whole horizon, and it is not in
    the last `approach_m` before a zone where it must yield (a wait at a stop line is no standoff,
    however long). This happens where traffic yields to the ego (the ego has the right of way, or
    already stands inside a junction) and the learned controller keeps braking for a conflict its
    plan predicts: both wait for each other for ever. The breaker then overrides the pedals with
    a creep at `a_creep` (steering stays the driver's) for up to `hold_s` or until `v_creep`; any
    objection (AEB, a box on the launch motion, a yield approach, the plan stopping) ends it.
    Deterministic: state is the stall clock and the release deadline, both reset per episode."""

    STALL_V = 0.3     # [m/s] "standing"
    PLAN_GO_V = 2.0   # [m/s] the plan asks to move

    def __init__(self, params: StallBreakerParams = StallBreakerParams(), dt: float = 0.1):
        self.p, self.dt = params, dt
        self.reset(None, [])

    @property
    def enabled(self) -> bool:
        return self.p.stall_s > 0.0

    def reset(self, centerline: Optional[np.ndarray], yield_zones) -> None:
        """centerline: (M, 2) [m] of the route; yield_zones: [(s_start, s_end)] [m] along it."""
        self._frame = FrenetFrame(centerline) if centerline is not None and self.enabled else None
        self._zones = list(yield_zones)
        self._stall, self._until, self._s = 0.0, -np.inf, None
        self.releases = 0

    def apply(self, cmd: np.ndarray, t: float, ego: np.ndarray, plan_v_max: float,
              motion_conflict_time: float, aeb_active: bool) -> bool:
        """Update the stall clock and, in a standoff, replace cmd's pedals by the creep (in place).
        t [s], plan_v_max [m/s], motion_conflict_time [s] (RiskAssessment's). Returns whether it acted."""
        if self._frame is None:
            return False
        v = float(ego[EGO["speed"]])
        self._stall = self._stall + self.dt if v < self.STALL_V else 0.0
        s, _ = self._frame.to_frenet(ego[[EGO["x"], EGO["y"]]], s_hint=self._s)
        self._s = s = float(s)
        approaching = any(s0 - self.p.approach_m <= s < s0 for s0, _ in self._zones)
        free = not aeb_active and not np.isfinite(motion_conflict_time)
        if not (free and plan_v_max >= self.PLAN_GO_V and not approaching and v < self.p.v_creep):
            self._until = min(self._until, t)       # any objection ends a creep
            return False
        if self._stall >= self.p.stall_s and t >= self._until:
            self._until = t + self.p.hold_s
            self.releases += 1
        if t >= self._until:
            return False
        cmd[CMD["throttle"]] = max(float(cmd[CMD["throttle"]]), self.p.a_creep / MAX_ACCEL)
        cmd[CMD["brake"]] = 0.0
        return True


def make_command(steer_rad: float, throttle: float, brake: float, turn_signal: int) -> np.ndarray:
    """Pack a (4,) CMD_FIELDS command; steer normalised by MAX_STEER."""
    cmd = np.zeros(4)
    cmd[CMD["steer"]] = np.clip(steer_rad / MAX_STEER, -1.0, 1.0)
    cmd[CMD["throttle"]] = np.clip(throttle, 0.0, 1.0)
    cmd[CMD["brake"]] = np.clip(brake, 0.0, 1.0)
    cmd[CMD["turn_signal"]] = float(np.sign(turn_signal))
    return cmd
