"""Reward terms of the paper's section III-C, one named function per term.

    R_path = r_lane1 + r_lane2 + r_lane3 + r_lane4 + r_dis                          (eq. 11)
    R_con  = r_suc + r_v + r_steer + r_yaw + r_lat1 + r_lat2 + r_lat3               (eq. 12)

Every weight is ≥ 0 and lives in `RewardWeights` (loadable from params/rewards.yaml); each term
carries its own sign. `path_reward` / `control_reward` return a dict with every term (for separate
logging) and the sum under "total".

Speed is only ever rewarded through its component along the lane, v·cos(φ) with φ the heading
error to the lane/plan: weaving or spinning lowers that component, so it cannot farm speed reward
(highway-env users report exactly that exploit with a plain |v| reward).
"""
from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field, fields
from typing import Dict, Union

import yaml

from ...config import params_file


# ---- inputs -------------------------------------------------------------------------------------------
@dataclass
class PathRewardInputs:
    """What the planner stage knows after one planning step (SI units)."""

    lane_changed: bool = False           # the plan ends in another lane than it started
    kept_lane: bool = True               # the ego stayed within its lane's bounds this step
    speed: float = 0.0                   # [m/s] ego speed
    heading_error: float = 0.0           # [rad] ego yaw minus lane direction
    speed_gain: float = 0.0              # [m/s] achievable speed in the target lane minus current lane's
    plan_collides: bool = False          # the risk module finds B_ego ∩ B_neighbor ≠ ∅ on the plan
    plan_infeasible: bool = False        # curvature / acceleration beyond the vehicle's limits
    route_deviation: float = 0.0         # [m] lateral distance of the plan's end from the route's lanes
    time_since_lane_change: float = math.inf  # [s] since the previous lane change ended
    tracking_error: float = 0.0          # [m] ego position deviation from the planned trajectory


@dataclass
class ControlRewardInputs:
    """What the controller stage knows after one control step (SI units)."""

    reached_plan_end: bool = False       # the tracked plan segment was completed
    collision: bool = False
    impact_speed: float = 0.0            # [m/s] relative speed at impact (severity)
    offroad: bool = False
    speed: float = 0.0                   # [m/s] ego speed
    speed_ref: float = 10.0              # [m/s] the plan's reference speed here
    heading_error: float = 0.0           # [rad] φ^ego: yaw minus plan direction, now
    heading_error_pre: float = 0.0       # [rad] φ^pre: yaw error at the preview point
    steer: float = 0.0                   # normalised steering command u^1 ∈ [-1, 1]
    steer_prev: float = 0.0              # previous step's steering command
    lateral_velocity: float = 0.0        # [m/s] body-frame lateral (side-slip) velocity
    lateral_error: float = 0.0           # [m] D^ego: signed lateral distance to the plan
    lateral_error_prev: float = 0.0      # [m] D^ego one control step earlier
    dt: float = 0.1                      # [s] control period


# ---- weights -------------------------------------------------------------------------------------------
@dataclass
class PathRewardWeights:
    lane_keep: float = 0.5               # r_lane1: per step, scaled by along-lane speed / v_ref
    lane_change: float = 1.0             # r_lane2: a lane change that gains ≥ speed_gain_threshold
    speed_gain_threshold: float = 2.0    # [m/s] r_lane2's speed-variation threshold
    unsafe: float = 20.0                 # r_lane3: colliding or infeasible plan ("massive" penalty)
    route_deviation: float = 1.0         # r_lane3: per metre beyond route_tolerance
    route_tolerance: float = 1.0         # [m]
    frequent_change: float = 1.0         # r_lane4: lane change sooner than min_change_interval
    min_change_interval: float = 3.0     # [s]
    distance: float = 0.5                # r_dis: per tracking_scale metres of deviation
    tracking_scale: float = 1.0          # [m]
    v_ref: float = 10.0                  # [m/s] speed that earns the full r_lane1


@dataclass
class ControlRewardWeights:
    success: float = 1.0                 # r_suc: plan segment completed
    collision: float = 10.0              # r_suc: collision, times (1 + impact_speed / impact_scale)
    impact_scale: float = 10.0           # [m/s]
    offroad: float = 5.0                 # r_suc
    speed: float = 0.5                   # r_v: 1 at v_along = speed_ref, falls linearly
    steer: float = 0.05                  # r_steer: steer²
    steer_rate: float = 0.2              # r_steer: (Δsteer)²
    yaw: float = 0.2                     # r_yaw: (φ^pre / yaw_scale)²
    yaw_scale: float = 0.5               # [rad]
    lat_velocity: float = 0.1            # r_lat1: |v_lat| / lat_velocity_scale
    lat_velocity_scale: float = 1.0      # [m/s]
    lat_distance: float = 0.3            # r_lat2: |D| / lat_distance_scale
    lat_distance_scale: float = 1.0      # [m]
    lat_rate: float = 0.2                # r_lat3: |dD/dt| / lat_rate_scale
    lat_rate_scale: float = 1.0          # [m/s]


@dataclass
class RewardWeights:
    path: PathRewardWeights = field(default_factory=PathRewardWeights)
    control: ControlRewardWeights = field(default_factory=ControlRewardWeights)

    @classmethod
    def from_dict(cls, d: dict) -> "RewardWeights":
        unknown = set(d) - {"path", "control"}
        if unknown:
            raise ValueError(f"unknown reward sections {sorted(unknown)} (expected 'path', 'control')")
        return cls(path=_build(PathRewardWeights, d.get("path") or {}, "path"),
                   control=_build(ControlRewardWeights, d.get("control") or {}, "control"))

    @classmethod
    def from_yaml(cls, path: Union[str, os.PathLike]) -> "RewardWeights":
        """Load params/rewards.yaml: a ROS params file (`<node or /**>: ros__parameters: rewards:`)
        or a plain mapping with a top-level `rewards:` (or `path:`/`control:`) key."""
        with open(path) as fh:
            doc = yaml.safe_load(fh) or {}
        for section in doc.values() if isinstance(doc, dict) else ():
            if isinstance(section, dict) and "ros__parameters" in section:
                doc = section["ros__parameters"]
                break
        return cls.from_dict(doc.get("rewards", doc))

    def to_dict(self) -> dict:
        return asdict(self)


def _build(cls, d: dict, name: str):
    known = {f.name for f in fields(cls)}
    unknown = set(d) - known
    if unknown:
        raise ValueError(f"unknown reward weight(s) rewards.{name}.{sorted(unknown)}; known: {sorted(known)}")
    values = {}
    for k, v in d.items():
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"rewards.{name}.{k} must be a number, got {v!r}") from None
        if not math.isfinite(v) or v < 0.0:
            raise ValueError(f"rewards.{name}.{k} must be finite and >= 0 (terms carry the sign), got {v}")
        values[k] = v
    return cls(**values)


def default_rewards_yaml() -> str:
    """Path of params/rewards.yaml (config.params_file: source checkout or installed share/)."""
    return str(params_file("rewards.yaml"))


def along_lane_speed(speed: float, heading_error: float) -> float:
    """[m/s] the speed component along the lane: the only speed that earns reward."""
    return speed * math.cos(heading_error)


# ---- R_path (eq. 11) -----------------------------------------------------------------------------------------
def r_lane1(x: PathRewardInputs, w: PathRewardWeights) -> float:
    """Lane keeping: while the ego stays in its lane, reward ∝ along-lane speed / v_ref ∈ [0, 1]."""
    if not x.kept_lane or x.lane_changed:
        return 0.0
    return w.lane_keep * min(max(along_lane_speed(x.speed, x.heading_error) / w.v_ref, 0.0), 1.0)


def r_lane2(x: PathRewardInputs, w: PathRewardWeights) -> float:
    """Necessary lane change: +w when it gains at least the speed-variation threshold, -w otherwise
    (stable lane keeping is preferred while the traffic flows smoothly)."""
    if not x.lane_changed:
        return 0.0
    return w.lane_change if x.speed_gain >= w.speed_gain_threshold else -w.lane_change


def r_lane3(x: PathRewardInputs, w: PathRewardWeights) -> float:
    """Lane-change / plan safety: a massive penalty for a colliding or infeasible plan, plus a
    penalty per metre the plan leaves the route beyond the tolerance."""
    penalty = w.unsafe if (x.plan_collides or x.plan_infeasible) else 0.0
    penalty += w.route_deviation * max(abs(x.route_deviation) - w.route_tolerance, 0.0)
    return -penalty


def r_lane4(x: PathRewardInputs, w: PathRewardWeights) -> float:
    """Frequent lane changes: a change within min_change_interval of the last one costs up to w,
    linearly less the longer ago the previous change was."""
    if not x.lane_changed or w.min_change_interval <= 0.0:
        return 0.0
    return -w.frequent_change * max(1.0 - x.time_since_lane_change / w.min_change_interval, 0.0)


def r_dis(x: PathRewardInputs, w: PathRewardWeights) -> float:
    """Distance tracking: -w per tracking_scale metres of deviation from the planned trajectory, capped at -w·3."""
    return -w.distance * min(abs(x.tracking_error) / w.tracking_scale, 3.0)


PATH_TERMS = (r_lane1, r_lane2, r_lane3, r_lane4, r_dis)


def path_reward(x: PathRewardInputs, w: PathRewardWeights) -> Dict[str, float]:
    """R_path (eq. 11): {"r_lane1": ..., ..., "r_dis": ..., "total": Σ}."""
    terms = {f.__name__: float(f(x, w)) for f in PATH_TERMS}
    terms["total"] = sum(terms.values())
    return terms


# ---- R_con (eq. 12) --------------------------------------------------------------------------------------------
def r_suc(x: ControlRewardInputs, w: ControlRewardWeights) -> float:
    """Completion (+w_success) and failure severity: collision -w_collision·(1 + impact/impact_scale),
    leaving the road -w_offroad."""
    r = w.success if x.reached_plan_end else 0.0
    if x.collision:
        r -= w.collision * (1.0 + max(x.impact_speed, 0.0) / w.impact_scale)
    if x.offroad:
        r -= w.offroad
    return r


def r_v(x: ControlRewardInputs, w: ControlRewardWeights) -> float:
    """Speed: w·(1 - |v_along - v_ref| / v_ref) ∈ [-w, w]; only the along-lane component counts."""
    v_ref = max(x.speed_ref, 1.0)
    err = abs(along_lane_speed(x.speed, x.heading_error) - x.speed_ref) / v_ref
    return w.speed * max(1.0 - err, -1.0)


def r_steer(x: ControlRewardInputs, w: ControlRewardWeights) -> float:
    """Steering: -w·u¹² - w_rate·(Δu¹)² (small, smooth steering)."""
    return -w.steer * x.steer ** 2 - w.steer_rate * (x.steer - x.steer_prev) ** 2


def r_yaw(x: ControlRewardInputs, w: ControlRewardWeights) -> float:
    """Predicted yaw error at the preview point: -w·min((φ^pre / yaw_scale)², 4)."""
    return -w.yaw * min((x.heading_error_pre / w.yaw_scale) ** 2, 4.0)


def r_lat1(x: ControlRewardInputs, w: ControlRewardWeights) -> float:
    """Lateral (side-slip) velocity: -w·min(|v_lat| / scale, 3)."""
    return -w.lat_velocity * min(abs(x.lateral_velocity) / w.lat_velocity_scale, 3.0)


def r_lat2(x: ControlRewardInputs, w: ControlRewardWeights) -> float:
    """Lateral distance to the plan: -w·min(|D| / scale, 3)."""
    return -w.lat_distance * min(abs(x.lateral_error) / w.lat_distance_scale, 3.0)


def r_lat3(x: ControlRewardInputs, w: ControlRewardWeights) -> float:
    """Rate of change of the lateral distance (anti ping-pong): -w·min(|ΔD/dt| / scale, 3)."""
    rate = (x.lateral_error - x.lateral_error_prev) / max(x.dt, 1e-6)
    return -w.lat_rate * min(abs(rate) / w.lat_rate_scale, 3.0)


CONTROL_TERMS = (r_suc, r_v, r_steer, r_yaw, r_lat1, r_lat2, r_lat3)


def control_reward(x: ControlRewardInputs, w: ControlRewardWeights) -> Dict[str, float]:
    """R_con (eq. 12): {"r_suc": ..., ..., "r_lat3": ..., "total": Σ}."""
    terms = {f.__name__: float(f(x, w)) for f in CONTROL_TERMS}
    terms["total"] = sum(terms.values())
    return terms
