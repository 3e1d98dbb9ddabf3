"""Sensor rig: which ground-truth objects the ego can perceive.

The paper perceives with a single front camera (CARLA's default camera FOV is 90 deg); its
failure analysis blames blind-spot collisions on that restricted field of view, so the front rig
is the default and `surround` (range only) is the panoramic comparison.

Model: an object is visible when its centre or any of its four bounding-box corners lies inside
the sensor's wedge (|bearing| <= fov/2 in the ego frame, measured from the mount point) and within
`range_m` of the mount point. The rig alone has no occlusion model: a vehicle hidden behind another
one is still seen (highway-env has no renderer-level visibility to take it from); the `occlusion`
sensing stress (core/perception/stress.py) adds one, with the other stresses (noise, misses,
latency) applied to the same detections. A box that only
crosses the wedge with an edge (no corner/centre inside, e.g. a long vehicle straddling a narrow
FOV at close range) is not detected; with 90 deg and car-sized boxes this is rare.

TrackMemory goes past the paper: its front camera forgets a car the moment it drifts beside the
ego, and that is where its (and our) blind-spot collisions come from. A tracker coasts a lost
track instead; TrackMemory keeps every vehicle seen in the last `memory_s` seconds, moved on at
its last seen speed and turn rate (`coast_objects`). Only the ego's own past detections are used.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from ...config import SENSORS
from ..prediction.kinematic import ctrv_offset
from ..types import EGO, EGO_FIELDS, OBJ, OBJ_FIELDS

SENSOR_KINDS = SENSORS     # the rigs (config.SENSORS): the paper's front camera, the 360 deg future-work rig


FRONT_FOV_DEG = 90.0   # [deg] default horizontal FOV of the front camera (CARLA's camera default)


TRACK_MEMORY_S = 2.0   # [s] default coasting time of a lost track (0 = the paper's memoryless camera)


@dataclass(frozen=True)
class SensorRig:
    """kind: 'front' (camera wedge) | 'surround' (360 deg, range only).
    fov_deg: [deg] full horizontal field of view, in (0, 360]; ignored for 'surround'.
    range_m: [m] detection range, > 0.  mount_x_m: [m] camera position ahead of the ego
    centre along its heading (0 = centre)."""

    kind: str = "front"
    fov_deg: float = FRONT_FOV_DEG
    range_m: float = 50.0
    mount_x_m: float = 0.0

    def __post_init__(self):
        if self.kind not in SENSOR_KINDS:
            raise ValueError(f"sensor kind must be one of {SENSOR_KINDS}, got {self.kind!r}")
        if not (np.isfinite(self.fov_deg) and 0.0 < self.fov_deg <= 360.0):
            raise ValueError(f"fov_deg must be in (0, 360], got {self.fov_deg}")
        if not (np.isfinite(self.range_m) and self.range_m > 0.0):
            raise ValueError(f"range_m must be > 0, got {self.range_m}")
        if not np.isfinite(self.mount_x_m):
            raise ValueError(f"mount_x_m must be finite, got {self.mount_x_m}")

    @property
    def half_fov(self) -> float:
        """[rad] half angle of the wedge (pi for surround)."""
        return np.pi if self.kind == "surround" else np.deg2rad(self.fov_deg) / 2.0

    def visible(self, ego: np.ndarray, objects: np.ndarray) -> np.ndarray:
        """(N,) bool: which rows of `objects` (OBJ_FIELDS) the rig sees from `ego` (EGO_FIELDS)."""
        return self.sample_points(ego, objects)[2].any(axis=1)

    def mount(self, ego: np.ndarray) -> np.ndarray:
        """(2,) [m] the sensor's position in the map frame."""
        e = np.asarray(ego, dtype=np.float64)
        yaw = e[EGO["yaw"]]
        return np.array([e[EGO["x"]] + self.mount_x_m * np.cos(yaw), e[EGO["y"]] + self.mount_x_m * np.sin(yaw)])

    def sample_points(self, ego: np.ndarray, objects: np.ndarray):
        """The centre and four box corners of every object, (N, 5) x and y relative to the mount
        point (map-frame axes), and (N, 5) bool: the points inside the sensor's wedge and range.
        An object is visible when any of its points is (core.perception.stress's occlusion then
        tests the rays to them)."""
        e = np.asarray(ego, dtype=np.float64)
        if e.shape != (len(EGO_FIELDS),):
            raise ValueError(f"ego must have shape ({len(EGO_FIELDS)},), got {e.shape}")
        obj = np.asarray(objects, dtype=np.float64)
        if obj.size == 0:
            n = 0 if obj.ndim < 2 else obj.shape[0]
            return np.zeros((n, 5)), np.zeros((n, 5)), np.zeros((n, 5), dtype=bool)
        if obj.ndim != 2 or obj.shape[1] != len(OBJ_FIELDS):
            raise ValueError(f"objects must have shape (N, {len(OBJ_FIELDS)}), got {obj.shape}")
        if not (np.all(np.isfinite(e)) and np.all(np.isfinite(obj))):
            raise ValueError("ego/objects contain NaN or inf")
        ex, ey, eyaw = e[EGO["x"]], e[EGO["y"]], e[EGO["yaw"]]
        c, s = np.cos(eyaw), np.sin(eyaw)
        mx, my = ex + self.mount_x_m * c, ey + self.mount_x_m * s
        # centre + 4 corners of every box, (N, 5, 2) in the map frame
        yaw = obj[:, OBJ["yaw"]]
        hl, hw = obj[:, OBJ["length"]] / 2.0, obj[:, OBJ["width"]] / 2.0
        sl = np.array([0.0, 1.0, 1.0, -1.0, -1.0])
        sw = np.array([0.0, 1.0, -1.0, 1.0, -1.0])
        lx, ly = sl * hl[:, None], sw * hw[:, None]
        cy, sy = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        px = obj[:, OBJ["x"], None] + cy * lx - sy * ly - mx
        py = obj[:, OBJ["y"], None] + sy * lx + cy * ly - my
        # into the sensor frame (x forward, y left)
        fx, fy = c * px + s * py, -s * px + c * py
        inside = np.hypot(fx, fy) <= self.range_m
        if self.kind == "front" and self.fov_deg < 360.0:
            inside &= np.abs(np.arctan2(fy, fx)) <= self.half_fov
        return px, py, inside

    def filter(self, ego: np.ndarray, objects: np.ndarray) -> np.ndarray:
        """The visible rows of `objects` (a copy, row order kept)."""
        obj = np.asarray(objects, dtype=np.float64)
        if obj.size == 0:
            return obj.reshape(0, len(OBJ_FIELDS))
        return obj[self.visible(ego, obj)]


def check_front_fov(sensor: str, fov_deg: float) -> float:
    """A front-camera FOV [deg] given for `sensor`, checked the way SensorRig checks it: ValueError
    unless the sensor is the front camera and the FOV is in (0, 360]. Returns it as a float. The
    one check behind `stgat-hrl evaluate --fov-deg` and `stgat-hrl-launch --fov-deg`."""
    if sensor != "front":
        raise ValueError(f"fov_deg applies to the front camera, not the {sensor!r} sensor")
    return SensorRig("front", fov_deg=float(fov_deg)).fov_deg


def make_sensor(kind: str = "front", fov_deg: float = FRONT_FOV_DEG, range_m: float = 50.0,
                mount_x_m: float = 0.0) -> SensorRig:
    """Factory used by drivers/stages that take a sensor name from a CLI flag or ROS parameter."""
    return SensorRig(kind=kind, fov_deg=fov_deg, range_m=range_m, mount_x_m=mount_x_m)


class TrackMemory:
    """Coasts lost tracks: update(t, detected) returns the detected rows plus, for every vehicle
    seen within the last memory_s [s] but not now, its last detection advanced to t at constant
    speed and yaw rate. memory_s = 0 returns the detections unchanged.

    update(t, detected, stamp): detections made at `stamp` < t (a delayed detector,
    stress.Detector.stamp) are first advanced to t the same way (latency compensation; their
    accelerations kept), with or without memory."""

    def __init__(self, memory_s: float = TRACK_MEMORY_S):
        if not (np.isfinite(memory_s) and memory_s >= 0.0):
            raise ValueError(f"memory_s must be a finite number of seconds >= 0, got {memory_s}")
        self.memory_s = float(memory_s)
        self._tracks: dict = {}   # id -> (t last seen [s], OBJ_FIELDS row then)

    def reset(self) -> None:
        self._tracks.clear()

    def update(self, t: float, detected: np.ndarray, stamp: Optional[float] = None) -> np.ndarray:
        if stamp is not None and t - stamp > 1e-9 and len(detected):
            detected = coast_objects(detected, np.full(len(detected), t - stamp), keep_accel=True)
        if self.memory_s <= 0.0:
            return detected
        det = np.asarray(detected, dtype=np.float64).reshape(-1, len(OBJ_FIELDS))
        ids = det[:, OBJ["id"]].astype(np.int64)
        for i, row in zip(ids, det):
            self._tracks[int(i)] = (t, row.copy())
        now = set(ids.tolist())
        stale = [i for i, (ts, _) in self._tracks.items() if t - ts > self.memory_s + 1e-9 or t < ts]
        for i in stale:
            del self._tracks[i]
        lost = [(ts, row) for i, (ts, row) in self._tracks.items() if i not in now]
        if not lost:
            return det
        age = np.array([t - ts for ts, _ in lost])
        return np.concatenate([det, coast_objects(np.stack([row for _, row in lost]), age)], axis=0)


def coast_objects(rows: np.ndarray, age: np.ndarray, keep_accel: bool = False) -> np.ndarray:
    """OBJ_FIELDS rows advanced by age [s] (per row) at constant speed and yaw rate, accelerations
    zeroed (keep_accel: left as measured): where a lost track is now if it kept its motion."""
    out = np.array(rows, dtype=np.float64, copy=True)
    age = np.asarray(age, dtype=np.float64)
    w = out[:, OBJ["yaw_rate"]]
    v = np.hypot(out[:, OBJ["vx"]], out[:, OBJ["vy"]])
    dx, dy, th = ctrv_offset(v, np.arctan2(out[:, OBJ["vy"]], out[:, OBJ["vx"]]), w, age)
    out[:, OBJ["x"]] += dx
    out[:, OBJ["y"]] += dy
    out[:, OBJ["yaw"]] = (out[:, OBJ["yaw"]] + w * age + np.pi) % (2.0 * np.pi) - np.pi
    out[:, OBJ["vx"]], out[:, OBJ["vy"]] = v * np.cos(th), v * np.sin(th)
    if not keep_accel:
        out[:, OBJ["ax"]] = 0.0
        out[:, OBJ["ay"]] = 0.0
    return out
