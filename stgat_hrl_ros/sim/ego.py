"""Ego vehicle: kinematic bicycle driven by [steer, throttle, brake, turn_signal] with a real brake.

State is kept in highway-env's screen frame (y down) so the vehicle renders with the stock
graphics; `steer` > 0 turns left in the map frame (REP-103, counter-clockwise yaw rate); the
sign flip to the screen frame happens here, once.
"""
from __future__ import annotations

import math

import numpy as np
from highway_env.vehicle.kinematics import Vehicle

from ..core.types import CMD, EGO_LENGTH_M, MAX_BRAKE, MAX_STEER, command_accel


class EgoVehicle(Vehicle):
    """Kinematic bicycle (CoG mid-wheelbase, wheelbase = LENGTH) with throttle/brake split.

    Speed never goes negative: braking (and rolling) stops at 0 within the step, no reverse.
    """

    LENGTH = EGO_LENGTH_M
    WIDTH = 2.0
    MAX_SPEED = 20.0      # [m/s]
    color = (50, 200, 0)

    def __init__(self, road, position, heading: float = 0.0, speed: float = 0.0):
        super().__init__(None, position, heading, speed)
        self.road = road
        self.steer_map = 0.0          # [rad] applied front wheel angle, map frame (+ = left)
        self.accel = 0.0              # [m/s^2] applied longitudinal acceleration
        self.turn_signal = 0
        self.yaw_rate_map = 0.0       # [rad/s]
        self.action = {"steering": 0.0, "acceleration": 0.0}

    def apply_command(self, cmd) -> None:
        cmd = np.asarray(cmd, dtype=float).reshape(-1)
        if cmd.shape[0] != 4 or not np.all(np.isfinite(cmd)):
            raise ValueError(f"cmd must be 4 finite floats [steer, throttle, brake, signal], got {cmd!r}")
        steer = float(np.clip(cmd[CMD["steer"]], -1.0, 1.0)) * MAX_STEER
        throttle = float(np.clip(cmd[CMD["throttle"]], 0.0, 1.0))
        brake = float(np.clip(cmd[CMD["brake"]], 0.0, 1.0))
        self.steer_map = steer
        self.accel = command_accel(throttle, brake)
        self.turn_signal = int(np.clip(np.rint(cmd[CMD["turn_signal"]]), -1, 1))
        self.action = {"steering": -steer, "acceleration": self.accel}

    def step(self, dt: float) -> None:
        if self.crashed:
            self.accel = -MAX_BRAKE
        delta = -self.steer_map                      # screen frame
        beta = math.atan(0.5 * math.tan(delta))
        v = self.speed
        self.position = self.position + v * dt * np.array([math.cos(self.heading + beta),
                                                            math.sin(self.heading + beta)])
        yaw_rate = v * math.sin(beta) / (self.LENGTH / 2)
        self.heading = self.heading + yaw_rate * dt
        self.yaw_rate_map = -yaw_rate
        v_new = v + self.accel * dt
        self.speed = float(min(max(v_new, 0.0), self.MAX_SPEED))

    def velocity_map(self) -> np.ndarray:
        """Velocity of the centre in the map frame (includes the slip angle)."""
        beta = math.atan(0.5 * math.tan(-self.steer_map))
        ang = self.heading + beta
        return np.array([self.speed * math.cos(ang), -self.speed * math.sin(ang)])

    @property
    def velocity(self) -> np.ndarray:   # screen frame, used by highway-env utilities
        beta = math.atan(0.5 * math.tan(-self.steer_map))
        return self.speed * np.array([math.cos(self.heading + beta), math.sin(self.heading + beta)])

    def on_state_update(self) -> None:
        pass
