"""Sensing stresses: what the sensor rig's detections lose or get wrong, applied where the rig
filters the objects (Detector.detect), so every driver, in-process or behind perception_node, sees
the same degraded detections.

Applied in this order, per frame:
- `occlusion` (on = 1 / off = 0): ray occlusion from the sensor's mount point. An object stays
  detected only if one of the rig's sample points (centre and four box corners) that lies in the
  sensor's view has a clear line of sight: the segment from the mount point to it crosses no
  other object's box (boxes shrunk by 0.1 m, so touching neighbours do not hide each other). A
  vehicle wholly behind another one in the camera's view is not detected. Every object, seen or
  not, occludes; the ego does not.
- `misses=p` (in [0, 1]): each detection is dropped with probability p, independently per object
  and frame.
- `noise=sigma` (>= 0 m): white Gaussian noise per detection and frame: x and y each with sigma;
  heading with sigma_yaw = sqrt(2) sigma / 5 m [rad] (a car's two ends 5 m apart, each located
  with sigma: sigma = 1 m -> 16 deg); speed with sigma_v = sqrt(2) sigma / 1 s [m/s] (a speed
  differenced from two positions 1 s apart: sigma = 1 m -> 1.4 m/s), clamped >= 0, the velocity
  turned with the heading error. Accelerations, yaw rate and size are left as they are.
- `latency=k` (whole frames >= 0): the detections a driver gets at frame t are those made at
  frame t - k (none in an episode's first k frames); the ego's own state is not delayed. They
  carry their capture time (`Detector.stamp`), as a real detector's header stamp does, and the
  track memory advances them to the frame's time (sensor.TrackMemory.update: latency
  compensation), so what the delay costs is what that extrapolation misses.

Determinism: misses and noise draw from their own generators, seeded from (SENSING_STREAM, the
episode seed) by `Detector.reset(seed)`; the simulator's and the traffic stresses' streams are
untouched, and with no sensing stress (or all levels 0) `detect` is `SensorRig.filter` exactly.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Mapping, Optional

import numpy as np

from ..types import OBJ, OBJ_FIELDS
from .sensor import SensorRig

SENSING_STRESSES = ("noise", "misses", "latency", "occlusion")
SENSING_STREAM = 0x5E45E            # entropy tag of the sensing stresses' generators
NOISE_YAW_PER_M = np.sqrt(2.0) / 5.0     # [rad/m] sigma_yaw / sigma
NOISE_SPEED_PER_M = np.sqrt(2.0) / 1.0   # [(m/s)/m] sigma_v / sigma
OCCLUDER_SHRINK_M = 0.1             # [m] occluding boxes are this much smaller on every side


@dataclass(frozen=True)
class SensingStress:
    """noise: position sigma [m]; misses: drop probability per detection and frame; latency:
    [frames] delay; occlusion: ray occlusion on/off. All zero = no stress."""

    noise: float = 0.0
    misses: float = 0.0
    latency: int = 0
    occlusion: bool = False

    def __post_init__(self):
        if not (np.isfinite(self.noise) and self.noise >= 0.0):
            raise ValueError(f"stress noise={self.noise}: sigma must be >= 0 m")
        if not (np.isfinite(self.misses) and 0.0 <= self.misses <= 1.0):
            raise ValueError(f"stress misses={self.misses}: the probability must be in [0, 1]")
        if int(self.latency) != self.latency or self.latency < 0:
            raise ValueError(f"stress latency={self.latency}: the delay must be a whole number of frames >= 0")
        object.__setattr__(self, "latency", int(self.latency))
        object.__setattr__(self, "occlusion", bool(self.occlusion))

    @classmethod
    def from_levels(cls, levels: Mapping[str, float]) -> Optional["SensingStress"]:
        """The sensing part of {name: level} (other names are ignored); None when it has none."""
        mine = {k: v for k, v in dict(levels).items() if k in SENSING_STRESSES}
        if not mine:
            return None
        occ = mine.get("occlusion", 0.0)
        if occ not in (0, 1, 0.0, 1.0, True, False):
            raise ValueError(f"stress occlusion={occ}: on (1) or off (0)")
        return cls(noise=float(mine.get("noise", 0.0)), misses=float(mine.get("misses", 0.0)),
                   latency=mine.get("latency", 0), occlusion=bool(occ))

    @property
    def active(self) -> bool:
        return self.noise > 0.0 or self.misses > 0.0 or self.latency > 0 or self.occlusion


class Detector:
    """The detections of one rig under an optional SensingStress: detect(ego, objects) -> rows
    (OBJ_FIELDS), what TrackMemory and the graph get. reset(seed) at every episode start."""

    def __init__(self, rig: SensorRig, stress: Optional[SensingStress] = None):
        self.rig = rig
        self.stress = stress if stress is not None and stress.active else None
        self.reset()

    def reset(self, seed: Optional[int] = None) -> None:
        entropy = [SENSING_STREAM, 0 if seed is None else int(seed)]
        self._rng_miss = np.random.default_rng(np.random.SeedSequence(entropy + [0]))
        self._rng_noise = np.random.default_rng(np.random.SeedSequence(entropy + [1]))
        self._queue: deque = deque()
        self.stamp: Optional[float] = None

    def detect(self, ego: np.ndarray, objects: np.ndarray, t: Optional[float] = None) -> np.ndarray:
        """The detections returned at the frame of time t [s]; `self.stamp` is then when they were
        made (t itself unless `latency` delays them; None where t is not given)."""
        st = self.stress
        self.stamp = t
        if st is None:
            return self.rig.filter(ego, objects)
        obj = np.asarray(objects, dtype=np.float64)
        if obj.size == 0:
            det = obj.reshape(0, len(OBJ_FIELDS))
        else:
            px, py, inside = self.rig.sample_points(ego, obj)
            if st.occlusion:
                inside &= ~occluded_points(px, py, obj, self.rig.mount(ego))
            det = obj[inside.any(axis=1)]
        if st.misses > 0.0:
            det = det[self._rng_miss.random(len(det)) >= st.misses]
        if st.noise > 0.0:
            det = add_noise(det, st.noise, self._rng_noise)
        if st.latency > 0:
            self._queue.append((t, det))
            if len(self._queue) <= st.latency:
                return np.zeros((0, len(OBJ_FIELDS)))
            self.stamp, det = self._queue.popleft()
        return det


def add_noise(rows: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """rows (OBJ_FIELDS) with position, heading and speed noise of position sigma [m] (module doc)."""
    out = np.array(rows, dtype=np.float64, copy=True)
    n = len(out)
    if n == 0:
        return out
    z = rng.standard_normal((n, 4))
    out[:, OBJ["x"]] += sigma * z[:, 0]
    out[:, OBJ["y"]] += sigma * z[:, 1]
    dyaw = NOISE_YAW_PER_M * sigma * z[:, 2]
    out[:, OBJ["yaw"]] = (out[:, OBJ["yaw"]] + dyaw + np.pi) % (2.0 * np.pi) - np.pi
    v = np.hypot(out[:, OBJ["vx"]], out[:, OBJ["vy"]])
    th = np.arctan2(out[:, OBJ["vy"]], out[:, OBJ["vx"]]) + dyaw
    v = np.maximum(v + NOISE_SPEED_PER_M * sigma * z[:, 3], 0.0)
    out[:, OBJ["vx"]], out[:, OBJ["vy"]] = v * np.cos(th), v * np.sin(th)
    return out


def occluded_points(px: np.ndarray, py: np.ndarray, objects: np.ndarray, mount: np.ndarray) -> np.ndarray:
    """(N, 5) bool: the segment from the mount point to sample point (px, py) [m, relative to the
    mount, SensorRig.sample_points] of object i crosses the box of another object k != i (boxes
    shrunk by OCCLUDER_SHRINK_M; a box around the mount point itself is ignored)."""
    obj = np.asarray(objects, dtype=np.float64)
    n = len(obj)
    if n < 2:
        return np.zeros(px.shape, dtype=bool)
    ox, oy = obj[:, OBJ["x"]] - mount[0], obj[:, OBJ["y"]] - mount[1]
    c, s = np.cos(obj[:, OBJ["yaw"]]), np.sin(obj[:, OBJ["yaw"]])
    hl = np.maximum(obj[:, OBJ["length"]] / 2.0 - OCCLUDER_SHRINK_M, 0.0)
    hw = np.maximum(obj[:, OBJ["width"]] / 2.0 - OCCLUDER_SHRINK_M, 0.0)
    # the segment t * p, t in [0, 1], in each occluder's box frame: a + t d
    ax, ay = -(c * ox + s * oy), -(-s * ox + c * oy)                        # (K,)
    P, Q = px[:, :, None], py[:, :, None]                                   # (N, 5, 1)
    dx, dy = c * P + s * Q, -s * P + c * Q                                  # (N, 5, K)
    lo = np.zeros(dx.shape)
    hi = np.ones(dx.shape)
    for a, d, h in ((ax, dx, hl), (ay, dy, hw)):
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (-h - a) / d, (h - a) / d
        par = d == 0.0
        inside = np.abs(a) < h
        t_in = np.where(par, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
        t_out = np.where(par, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
        lo, hi = np.maximum(lo, t_in), np.minimum(hi, t_out)
    hit = lo < hi
    hit[np.arange(n), :, np.arange(n)] = False                              # an object does not hide itself
    hit[:, :, (np.abs(ax) < hl) & (np.abs(ay) < hw)] = False                # a box around the sensor
    return hit.any(axis=2)
