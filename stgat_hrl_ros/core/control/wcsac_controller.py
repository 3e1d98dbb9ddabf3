"""The WCSAC tracking controller of GAT-HRL (paper III-B, eqs. 6, 7, 9) behind the AEB shield.

    WCSACController.step(t, ego, plan, latent, risk) -> cmd (4,)   (like control.tracker.ControllerStage)

State s^c (names in CONTROLLER_FIELDS): [v, D, phi, D_pre, phi_pre] (eq. 6, control.tracker.
tracking_errors on the plan) + plan speed reference and its change, curvature feed-forward,
applied steer, the risk module's output (risk, time to first conflict, closest distance);
s-bar = concat(s^c, c_t) (eq. 7).

Action a^c = (u^1, u^2, u^3) in [-1, 1]^3: steer (normalised), one throttle(+)/brake(-) axis,
turn signal (rounded to -1/0/+1) -> core.types CMD_FIELDS command.

A plan whose manoeuvre is "pass" (core.planning.blocked: moving over beside a vehicle that blocks
the route lane, and back) is tracked by the classical tracker (control.tracker.ControllerStage, the
expert the policy was cloned from) instead of the policy, behind the same shields. The policy was
trained on route-lane plans without obstacles: asked to crawl past a standing car at 1 m/s it kept
braking for the car its risk inputs saw a few metres ahead, and stood behind it to the time limit
(FINDINGS §22).

A plan whose manoeuvre is "hold" (the pass layer's cap that stops the ego `hold_gap_m` behind a
vehicle that may block the lane) is the policy's, with pedals no faster than the classical tracker's
on the same plan (cautious_pedals): the policy lagged behind the cap and crept on at a standstill
plan, stopped 1.5-4.5 m behind the car, where no move over fits, and stood there (FINDINGS §22).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..frenet import FrenetFrame, RouteFollower
from ..geometry import wrap_angle
from ..planning.sac_planner import field_index, yield_zones
from ..planning.trajectory import PlannedTrajectory
from ..prediction.context import context_dim, with_context
from ..risk import RiskAssessment
from ..types import A_SCALE, CMD, DT, EGO, MAX_STEER, V_SCALE, Route, command_accel
from .shield import StallBreaker, StallBreakerParams, YieldGate, YieldGateParams, aeb_override
from .tracker import ControllerStage, tracking_errors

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


# the safety-critic ablation: eq. 6 + the plan's references + c_t, without the risk module's
# outputs, so that the eq. 10 safety critic (trained on the risk cost) must keep the car safe
NO_RISK_CONTROLLER_FIELDS = tuple(f for f in CONTROLLER_FIELDS if f not in ("risk", "ttc", "min_dist"))
# the risk module's conflicts without the closest predicted distance: min_dist also falls for cars that
# share no conflict with the plan (a neighbour in the other ring lane), and a controller that reads it
# brakes for them (docs/FINDINGS.md 27)
NO_DIST_CONTROLLER_FIELDS = tuple(f for f in CONTROLLER_FIELDS if f != "min_dist")
CONTROLLER_STATES = {"map": CONTROLLER_FIELDS, "mapless": CONTROLLER_FIELDS, "norisk": NO_RISK_CONTROLLER_FIELDS,
                     "nodist": NO_DIST_CONTROLLER_FIELDS}
# (the controller never read the map: "mapless" is the same state; its StallBreaker does, see shield)

CONTROLLER_ACT_DIM = 3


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
    aeb_hold_s: float = 0.0       # [s] after the AEB acted, throttle cut and at least AEB_HOLD_BRAKE until it
                                  #     has been quiet this long (hysteresis: a conflict that flickers with
                                  #     noisy detections holds the car instead of letting the policy push on
                                  #     every quiet frame); 0 = off, and off in every policy (FINDINGS §26)
    aeb_hold_queue: bool = False  # the hold only after the AEB stopped the ego for a vehicle standing in its
                                  #     lane ahead (RiskAssessment.motion_conflict_queued: a queue), never
                                  #     for traffic crossing or merging at a yield line
    stall_s: float = 0.0          # [s] standoff release (core.control.shield.StallBreaker) after this long at
                                  #     rest; 0 = off. Needs the AEB (its motion check is the release test)
    breaker_reads_map: bool = True  # the StallBreaker keeps still in the last 30 m before a zone where
                                    #     the ego must yield (the route's map); False: the mapless stack
    yield_gate_s: float = 0.0     # [s] gap acceptance at yield lines (core.control.shield.YieldGate): hold
                                  #     the ego before a zone where it must yield while its crossing check
                                  #     (RiskAssessment.crossing_conflict_time) meets a box sooner than this
                                  #     after the ego would have cleared the junction; 0 = off.
                                  #     Reads the route's map: not with breaker_reads_map False

    def __post_init__(self):
        if not (np.isfinite(self.aeb_hold_s) and self.aeb_hold_s >= 0.0):
            raise ValueError(f"aeb_hold_s must be a finite value >= 0, got {self.aeb_hold_s!r}")
        if self.aeb_hold_s > 0.0 and not self.aeb_time > 0.0:
            raise ValueError(f"aeb_hold_s={self.aeb_hold_s} holds the AEB's brake: it needs the AEB (aeb_time > 0)")
        if self.aeb_hold_queue and not self.aeb_hold_s > 0.0:
            raise ValueError("aeb_hold_queue limits the AEB hold: it needs aeb_hold_s > 0")
        if self.yield_gate_s > 0.0 and not self.breaker_reads_map:
            raise ValueError("the yield gate reads the map's yield zones: not in a mapless stack")
        if self.stall_s > 0.0 and not self.aeb_time > 0.0:
            raise ValueError(f"stall_s={self.stall_s} needs the AEB (aeb_time > 0): the release is "
                             "tested on the AEB's motion check")


# [x 8 m/s^2] the brake the AEB hold keeps at least (2 m/s^2: stops a creep, no hard stop at speed)
AEB_HOLD_BRAKE = 0.25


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


def cautious_pedals(cmd: np.ndarray, other: np.ndarray) -> np.ndarray:
    """cmd with other's throttle and brake where they ask for the lower acceleration
    (core.types.command_accel), else cmd unchanged; steer and signal stay cmd's."""
    def accel(c: np.ndarray) -> float:
        return command_accel(c[CMD["throttle"]], c[CMD["brake"]])

    if accel(other) >= accel(cmd):
        return cmd
    out = cmd.copy()
    out[CMD["throttle"]], out[CMD["brake"]] = other[CMD["throttle"]], other[CMD["brake"]]
    return out


class WCSACController:
    """WCSAC tracking controller (eqs. 6, 7, 9): (steer, throttle/brake, signal) = pi_2(s-bar^c)."""

    kind = "wcsac"

    def __init__(self, policy=None, context: str = "none", params: WCSACControllerParams = WCSACControllerParams(),
                 dt: float = DT, latent_dim: int = 32, fields=CONTROLLER_FIELDS):
        self.policy, self.context, self.p, self.dt = policy, context, params, dt
        self.fields = tuple(fields)   # the state's components (CONTROLLER_STATES), recorded in the weights
        self._idx = field_index(self.fields, CONTROLLER_FIELDS, "controller")
        self.obs_dim = len(self.fields) + context_dim(context, latent_dim)
        self._plan_id = None
        self._frame: Optional[FrenetFrame] = None
        self._plan_dv: Optional[np.ndarray] = None
        self.last_obs: Optional[np.ndarray] = None
        self.last_errors = None
        self.aeb_active = self.aeb_held = False
        self._aeb_last_t = -np.inf     # [s] when the AEB last acted (the hold's clock)
        self.breaker = StallBreaker(StallBreakerParams(stall_s=params.stall_s), dt)
        self.gate = YieldGate(YieldGateParams(gap_s=params.yield_gate_s))
        self.tracker = ControllerStage("stanley", dt=dt)     # drives "pass" plans, bounds "hold" ones
        self.tracking = False                                # the tracker runs (module docstring)

    def reset(self, route: Optional[Route] = None) -> None:
        self._plan_id, self._frame, self._plan_dv = None, None, None
        self.last_obs, self.last_errors = None, None
        self.aeb_active = self.aeb_held = False
        self._aeb_last_t = -np.inf
        self.tracker.reset(route)
        self.tracking = False
        zones = [] if route is None or not self.p.breaker_reads_map else yield_zones(route)
        follower = RouteFollower(route.centerline) if route is not None and (
            self.breaker.enabled or self.gate.enabled) else None    # one projection per step for both
        self.breaker.reset(follower, zones)
        self.gate.reset(follower, zones)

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
        full = np.array([
            v / V_SCALE, np.clip(D / 2.0, -5, 5), phi, np.clip(D_pre / 2.0, -5, 5), phi_pre, v_ref / V_SCALE,
            np.clip((v_ref - v) / 5.0, -3, 3), np.clip(a_ref / A_SCALE, -3, 3), np.clip(kap, -2, 2),
            np.clip(kap_pre, -2, 2), ego[EGO["steer"]] / MAX_STEER, min(float(risk.risk), 1.0), ttc, md,
            float(plan_turn_signal(plan)),
        ])
        return with_context("controller", full[self._idx], latent, self.context, self.obs_dim)

    def step(self, t: float, ego: np.ndarray, plan: PlannedTrajectory, latent: np.ndarray,
             risk: RiskAssessment, action: Optional[np.ndarray] = None) -> np.ndarray:
        """Same contract as ControllerStage.step. `action` (training only) overrides the policy."""
        obs = self.state(t, ego, plan, latent, risk)
        self.last_obs = obs
        tracked = action is None and plan.manoeuvre in ("pass", "hold")    # module docstring
        if tracked and not self.tracking:
            self.tracker.reset()                               # each pass or hold starts it afresh
        self.tracking = tracked
        if tracked and plan.manoeuvre == "pass":
            cmd = self.tracker.step(t, ego, plan, latent, risk)
        else:
            if action is None:
                if self.policy is None:
                    raise RuntimeError("WCSACController has no policy (load weights or pass action=)")
                action = self.policy(obs)
            cmd = action_to_command(action)
            if tracked:
                cmd = cautious_pedals(cmd, self.tracker.step(t, ego, plan, latent, risk))
        self.aeb_active = aeb_override(cmd, float(ego[EGO["speed"]]), float(risk.motion_conflict_time),
                                       self.p.aeb_time, self.p.aeb_margin)
        self.aeb_held = False
        if self.aeb_active and (risk.motion_conflict_queued or not self.p.aeb_hold_queue):
            self._aeb_last_t = t
        if not self.aeb_active and t - self._aeb_last_t < self.p.aeb_hold_s - 1e-9:
            cmd[CMD["throttle"]] = 0.0
            cmd[CMD["brake"]] = max(float(cmd[CMD["brake"]]), AEB_HOLD_BRAKE)
            self.aeb_held = True
        self.breaker.apply(cmd, t, ego, float(np.max(plan.v)), float(risk.motion_conflict_time),
                           self.aeb_active or self.aeb_held)
        self.gate.apply(cmd, ego, float(risk.crossing_conflict_time), bool(risk.crossing_conflict_standing))
        return cmd

    def brake(self) -> np.ndarray:
        """Full brake (stale inputs), as ControllerStage's node fallback."""
        from ..types import safe_command

        return safe_command()
