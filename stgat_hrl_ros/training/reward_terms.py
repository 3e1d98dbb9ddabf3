"""Adapters from the training envs' quantities to core/rl/rewards.py (eqs. 11 and 12).

The terms themselves (one named function each) and their weights (params/rewards.yaml) belong to
core/rl/rewards.py; this module only decides how the env fills `ControlRewardInputs` /
`PathRewardInputs`, and adds the planner's episode-terminal term (documented addition: R_path
has no term for reaching the goal or crashing; the weights are in params/hrl_training.yaml
`rewards.planner_terminal`), and the planner's time cost (documented addition: r_lane1 pays per
metre travelled whatever the speed, so without it nothing but the discount prefers a quicker
route; `planner_time_cost` in params/hrl_training.yaml, 0 = eq. 11 as written).

Interpretations (stgat_hrl_ros/training/README.md):
  controller  reached_plan_end: the frame that ends a held plan (every `period` frames) with
              |D| < 0.5 m, or the route's end.  impact_speed: ego speed at the collision.
              lateral_velocity: body-frame side-slip speed.
  planner     lane_changed: |d_end - d_start| > half a lane.  kept_lane: |d| < half a lane after
              the step.  speed_gain: the speed the target lane allows minus the current lane's at
              decision time (core.planning.lanes.lane_speed_gain).  plan_collides: the risk module
              finds an overlap on the plan at decision time (RiskAssessment.conflict).
              plan_infeasible: the plan's lateral acceleration v * dyaw/dt exceeds `lat_acc_max`.
              route_deviation: |d| at the plan's end.  tracking_error: mean |D| over the step.
"""
from __future__ import annotations

import math
from typing import Dict, Optional, Tuple

import numpy as np

from ..core.rl import rewards as CR

_WEIGHTS: Optional[CR.RewardWeights] = None


def weights() -> CR.RewardWeights:
    global _WEIGHTS
    if _WEIGHTS is None:
        _WEIGHTS = CR.RewardWeights.from_yaml(CR.default_rewards_yaml())
    return _WEIGHTS


def controller_reward(*, outcome: Optional[str], v: float, v_ref: float, heading_error: float,
                      heading_error_pre: float, steer: float, steer_prev: float, lateral_velocity: float,
                      D: float, D_prev: float, plan_end: bool, dt: float = 0.1,
                      control_w: Optional[CR.ControlRewardWeights] = None) -> Tuple[float, Dict[str, float]]:
    x = CR.ControlRewardInputs(
        reached_plan_end=bool(outcome == "success" or (plan_end and abs(D) < 0.5)),
        collision=outcome == "collision", impact_speed=float(v) if outcome == "collision" else 0.0,
        offroad=outcome == "offroad", speed=float(v), speed_ref=float(v_ref), heading_error=float(heading_error),
        heading_error_pre=float(heading_error_pre), steer=float(steer), steer_prev=float(steer_prev),
        lateral_velocity=float(lateral_velocity), lateral_error=float(D), lateral_error_prev=float(D_prev), dt=dt)
    terms = CR.control_reward(x, control_w or weights().control)
    total = terms.pop("total")
    return float(total), terms


def plan_lateral_accel(plan) -> float:
    """max |v * dyaw/dt| along a plan [m/s^2]."""
    if len(plan.times) < 2:
        return 0.0
    dyaw = np.diff(np.unwrap(plan.yaw)) / np.diff(plan.times)
    return float(np.max(np.abs(plan.v[1:] * dyaw)))


def _overridden(part: str, overrides: Optional[Dict[str, float]]):
    base = getattr(weights(), part)
    if not overrides:
        return base
    from dataclasses import asdict

    return getattr(CR.RewardWeights.from_dict({part: {**asdict(base), **overrides}}), part)


def path_weights(overrides: Optional[Dict[str, float]] = None) -> CR.PathRewardWeights:
    """params/rewards.yaml's eq. 11 weights, with training-config overrides (hrl_training.yaml
    `path_reward_overrides`, validated by core.rl.rewards)."""
    return _overridden("path", overrides)


def control_weights(overrides: Optional[Dict[str, float]] = None) -> CR.ControlRewardWeights:
    """params/rewards.yaml's eq. 12 weights, with training-config overrides (hrl_training.yaml
    `control_reward_overrides`, validated by core.rl.rewards)."""
    return _overridden("control", overrides)


def planner_reward(terminal_w: Dict[str, float], *, outcome: Optional[str], lane_changed: bool, kept_lane: bool,
                   speed: float, heading_error: float, speed_gain: float, plan_collides: bool,
                   plan_infeasible: bool, route_deviation: float, time_since_lane_change: float,
                   tracking_error: float, path_w: Optional[CR.PathRewardWeights] = None,
                   elapsed_s: float = 0.0, time_cost: float = 0.0) -> Tuple[float, Dict[str, float]]:
    """R_path (eq. 11) of one decision, plus the episode-terminal term and -time_cost [1/s] x
    elapsed_s [s of sim time the decision lasted]; returns (total, the terms by name)."""
    if time_cost < 0.0:
        raise ValueError(f"planner_time_cost must be >= 0 (a cost per second), got {time_cost}")
    x = CR.PathRewardInputs(lane_changed=bool(lane_changed), kept_lane=bool(kept_lane), speed=float(speed),
                            heading_error=float(heading_error), speed_gain=float(speed_gain),
                            plan_collides=bool(plan_collides), plan_infeasible=bool(plan_infeasible),
                            route_deviation=float(route_deviation),
                            time_since_lane_change=float(time_since_lane_change),
                            tracking_error=float(tracking_error))
    terms = CR.path_reward(x, path_w or weights().path)
    total = terms.pop("total")
    r_t = 0.0
    if outcome == "success":
        r_t = terminal_w["success"]
    elif outcome in ("collision", "offroad"):
        r_t = -terminal_w["collision"]
    elif outcome == "timeout":
        r_t = -terminal_w["timeout"]
    terms["r_terminal"] = r_t
    terms["r_time"] = r_time = -float(time_cost) * float(elapsed_s)
    return float(total + r_t + r_time), terms


def body_lateral_velocity(ego) -> float:
    from ..core.types import EGO

    yaw = ego[EGO["yaw"]]
    return float(-ego[EGO["vx"]] * math.sin(yaw) + ego[EGO["vy"]] * math.cos(yaw))
