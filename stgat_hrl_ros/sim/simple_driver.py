"""A small self-contained ego driver for renders, tests and benchmarks (not a baseline).

Pure pursuit on the route centre line, a proportional speed controller towards a constant
cruise speed (slower in curves), and an optional stop for a vehicle straight ahead.
"""
from __future__ import annotations

import math

import numpy as np

from ..core.types import EGO, MAX_STEER, OBJ, Observation, Route


class LaneKeepDriver:
    name = "lane-keep"

    def __init__(self, cruise: float = 7.0, lookahead: float = 6.0, brake_for_leader: bool = True):
        self.cruise = cruise
        self.lookahead = lookahead
        self.brake_for_leader = brake_for_leader
        self.route: Route | None = None
        self._i = 0

    def reset(self, route: Route, seed: int = 0) -> None:
        self.route = route
        self._i = 0
        seg = np.diff(route.centerline, axis=0)
        self._s = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
        hd = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
        self._curv = np.abs(np.gradient(hd, self._s[:-1])) if len(hd) > 2 else np.zeros(1)

    def act(self, obs: Observation) -> np.ndarray:
        c = self.route.centerline
        x, y, yaw, v = obs.ego[EGO["x"]], obs.ego[EGO["y"]], obs.ego[EGO["yaw"]], obs.ego[EGO["speed"]]
        i0 = max(0, self._i - 10)
        d = np.hypot(c[i0:i0 + 60, 0] - x, c[i0:i0 + 60, 1] - y)
        self._i = i0 + int(np.argmin(d))
        s_here = self._s[self._i]
        j = int(np.searchsorted(self._s, s_here + max(self.lookahead, 0.8 * v)))
        j = min(j, len(c) - 1)
        tx, ty = c[j] - np.array([x, y])
        alpha = math.atan2(ty, tx) - yaw
        alpha = (alpha + math.pi) % (2 * math.pi) - math.pi
        ld = max(math.hypot(tx, ty), 1e-3)
        delta = math.atan2(2.0 * 2.5 * math.sin(alpha), ld)      # wheelbase-ish 2.5 m to CoG
        k_ahead = float(np.max(self._curv[self._i:self._i + 30])) if self._i < len(self._curv) else 0.0
        v_ref = min(self.cruise, math.sqrt(2.0 / max(k_ahead, 1e-4)))
        if self.brake_for_leader and len(obs.objects):
            rel = obs.objects[:, [OBJ["x"], OBJ["y"]]] - np.array([x, y])
            fwd = rel @ np.array([math.cos(yaw), math.sin(yaw)])
            lat = rel @ np.array([-math.sin(yaw), math.cos(yaw)])
            ahead = (fwd > 0) & (np.abs(lat) < 2.5)
            if ahead.any():
                gap = float(np.min(fwd[ahead])) - 5.0
                v_ref = min(v_ref, max(0.0, 0.5 * (gap - 3.0)))
        err = v_ref - v
        throttle = float(np.clip(0.5 * err, 0.0, 1.0))
        brake = float(np.clip(-0.4 * err, 0.0, 1.0))
        return np.array([np.clip(delta / MAX_STEER, -1, 1), throttle, brake, float(self.route.turn)])
