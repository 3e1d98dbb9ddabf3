"""Plain-numpy data contract shared by sim/, core/, the evaluation harness and ros/.

Everything is in the `map` frame, REP-103: x east, y north, yaw counter-clockwise [rad],
SI units. highway-env's screen frame (y down) is converted exactly once, in `sim/`.

These arrays are what the simulator bridge publishes and what every driver consumes, so the
in-process evaluation and the ROS node graph see bit-identical inputs (float64 end to end).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional

import numpy as np

# ---- ego state vector (Observation.ego) -----------------------------------------------------
EGO_FIELDS = (
    "x",           # [m]
    "y",           # [m]
    "yaw",         # [rad] CCW from +x
    "vx",          # [m/s] map frame
    "vy",          # [m/s] map frame
    "ax",          # [m/s^2] map frame (finite difference over one step)
    "ay",          # [m/s^2]
    "yaw_rate",    # [rad/s]
    "speed",       # [m/s] >= 0
    "steer",       # [rad] front wheel angle actually applied
    "length",      # [m]
    "width",       # [m]
    "turn_signal", # -1 right, 0 off, +1 left
)
EGO = {name: i for i, name in enumerate(EGO_FIELDS)}

# ---- ground-truth object records (Observation.objects, one row per other vehicle) ------------
OBJ_FIELDS = (
    "id",          # stable integer id for the episode (float64-encoded)
    "x", "y", "yaw",
    "vx", "vy",
    "ax", "ay",
    "yaw_rate",
    "length", "width",
    "turn_signal", # -1 right, 0 straight/none, +1 left (the vehicle's intended manoeuvre)
)
OBJ = {name: i for i, name in enumerate(OBJ_FIELDS)}

# ---- control command (env action) -------------------------------------------------------------
CMD_FIELDS = (
    "steer",       # normalised [-1, 1] -> [-MAX_STEER, MAX_STEER]
    "throttle",    # [0, 1] -> [0, MAX_ACCEL]
    "brake",       # [0, 1] -> [0, MAX_BRAKE] deceleration; speed never goes negative
    "turn_signal", # -1 right, 0 off, +1 left (rounded)
)
CMD = {name: i for i, name in enumerate(CMD_FIELDS)}
MAX_STEER = np.pi / 4   # [rad]
MAX_ACCEL = 5.0         # [m/s^2]
MAX_BRAKE = 8.0         # [m/s^2]
EGO_LENGTH_M = 5.0      # [m] the ego's length (highway-env's vehicle; its kinematic bicycle's wheelbase)

OUTCOMES = ("success", "collision", "timeout", "offroad", "fault")   # fault: the node graph did not recover (ros/)


def command_accel(throttle: float, brake: float) -> float:
    """[m/s^2] the longitudinal acceleration a command's pedals (each in [0, 1]) ask for."""
    return float(throttle) * MAX_ACCEL - float(brake) * MAX_BRAKE


def safe_command() -> np.ndarray:
    """Full brake, wheels straight, signal off: what to apply when inputs are missing/stale."""
    return np.array([0.0, 0.0, 1.0, 0.0])


@dataclass
class ConflictZone:
    """A stretch of the ego route shared with, or crossed by, other lanes.

    s_start/s_end: [m] arc length along Route.centerline.
    ego_has_priority: False when the ego must yield here (entering a roundabout, minor arm).
    kind: 'merge' | 'cross' | 'diverge'.
    """
    s_start: float
    s_end: float
    ego_has_priority: bool
    kind: str = "cross"


@dataclass
class AdjacentLane:
    """A lane beside the route's, in the same direction, that the ego may change into and back.

    s_start/s_end: [m] arc length along Route.centerline where it runs beside the route lane.
    offset: [m] its centre's lateral offset from the route lane's (Frenet, left +).
    """
    s_start: float
    s_end: float
    offset: float


@dataclass
class Route:
    """The ego's route from an entry arm to an exit arm.

    centerline: (M, 2) [m] densely sampled polyline (<= 1 m spacing) along the route lanes.
    lane_width: [m]. speed_limit: [m/s]. route_id: small int naming the (entry, exit) pair,
    the v^3 'route ID' of the paper's eq. 5. turn: -1 right, 0 straight-ish, +1 left (which
    signal a driver should show). conflict_zones: where the route meets other traffic.
    adjacent_lanes: same-direction lanes beside the route lane (a stalled car ahead can be passed
    there; the learned policies never read them).
    """
    centerline: np.ndarray
    lane_width: float
    speed_limit: float
    route_id: int
    turn: int
    entry: str
    exit: str
    conflict_zones: List[ConflictZone] = field(default_factory=list)
    adjacent_lanes: List[AdjacentLane] = field(default_factory=list)

    @property
    def length(self) -> float:
        seg = np.diff(self.centerline, axis=0)
        return float(np.sum(np.hypot(seg[:, 0], seg[:, 1])))


@dataclass
class Observation:
    """What the simulator exposes at one frame (ground truth; sensors are applied in core/).

    t: [s] sim time. ego: (len(EGO_FIELDS),). objects: (N, len(OBJ_FIELDS)), rows sorted by id.
    """
    t: float
    ego: np.ndarray
    objects: np.ndarray
    frame: int = 0
    outcome: Optional[str] = None


DT = 0.1      # [s] frame period
T_H = 10      # [frames] history
T_F = 30      # [frames] prediction horizon

# scales of the learned policies' state inputs (every component O(1))
SCENARIO_INDEX = {"roundabout": 0, "fiveway": 1}
V_SCALE = 10.0               # [m/s]
A_SCALE = 3.0                # [m/s^2]
POS_SCALE = 20.0             # [m]
