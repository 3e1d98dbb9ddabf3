"""Classical tracking control: Stanley lateral law + PI speed loop, the eq. 6 tracking errors, and
ControllerStage (the classical counterpart of the WCSAC controller: same inputs, same command).

`tracking_errors` is the one place that computes eq. 6's (D_ego, phi_ego, D_pre, phi_pre), used by
both the WCSAC state and the rewards.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from ..frenet import FrenetFrame
from ..geometry import wrap_angle
from ..planning.trajectory import PlannedTrajectory
from ..risk import RiskAssessment
from ..types import CMD, DT, EGO, EGO_LENGTH_M, MAX_ACCEL, MAX_BRAKE, MAX_STEER, Route

WHEELBASE = EGO_LENGTH_M  # [m] highway-env's kinematic bicycle uses the vehicle length as wheelbase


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
    learned controller (core/control/wcsac_controller.py)."""
    dist = v * t_conflict - margin
    return -MAX_BRAKE if dist <= 0.5 else -min(MAX_BRAKE, v * v / (2.0 * dist))


def make_command(steer_rad: float, throttle: float, brake: float, turn_signal: int) -> np.ndarray:
    """Pack a (4,) CMD_FIELDS command; steer normalised by MAX_STEER."""
    cmd = np.zeros(4)
    cmd[CMD["steer"]] = np.clip(steer_rad / MAX_STEER, -1.0, 1.0)
    cmd[CMD["throttle"]] = np.clip(throttle, 0.0, 1.0)
    cmd[CMD["brake"]] = np.clip(brake, 0.0, 1.0)
    cmd[CMD["turn_signal"]] = float(np.sign(turn_signal))
    return cmd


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
