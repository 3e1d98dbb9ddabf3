"""Sensor rig: which ground-truth objects the ego can perceive.

The paper perceives with a single front camera (CARLA's default camera FOV is 90 deg); its
failure analysis blames blind-spot collisions on that restricted field of view, so the front rig
is the default and `surround` (range only) is the panoramic comparison.

Model: an object is visible when its centre or any of its four bounding-box corners lies inside
the sensor's wedge (|bearing| <= fov/2 in the ego frame, measured from the mount point) and within
`range_m` of the mount point. There is no occlusion model: a vehicle hidden behind another one is
still seen (highway-env has no renderer-level visibility to take it from). A box that only
crosses the wedge with an edge (no corner/centre inside, e.g. a long vehicle straddling a narrow
FOV at close range) is not detected; with 90 deg and car-sized boxes this is rare.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .types import EGO, EGO_FIELDS, OBJ, OBJ_FIELDS

SENSOR_KINDS = ("front", "surround")


@dataclass(frozen=True)
class SensorRig:
    """kind: 'front' (camera wedge) | 'surround' (360 deg, range only).
    fov_deg: [deg] full horizontal field of view, in (0, 360]; ignored for 'surround'.
    range_m: [m] detection range, > 0.  mount_x_m: [m] camera position ahead of the ego
    centre along its heading (0 = centre)."""

    kind: str = "front"
    fov_deg: float = 90.0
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
        e = np.asarray(ego, dtype=np.float64)
        if e.shape != (len(EGO_FIELDS),):
            raise ValueError(f"ego must have shape ({len(EGO_FIELDS)},), got {e.shape}")
        obj = np.asarray(objects, dtype=np.float64)
        if obj.size == 0:
            return np.zeros(0 if obj.ndim < 2 else obj.shape[0], dtype=bool)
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
        return inside.any(axis=1)

    def filter(self, ego: np.ndarray, objects: np.ndarray) -> np.ndarray:
        """The visible rows of `objects` (a copy, row order kept)."""
        obj = np.asarray(objects, dtype=np.float64)
        if obj.size == 0:
            return obj.reshape(0, len(OBJ_FIELDS))
        return obj[self.visible(ego, obj)]


def make_sensor(kind: str = "front", fov_deg: float = 90.0, range_m: float = 50.0, mount_x_m: float = 0.0) -> SensorRig:
    """Factory used by drivers/stages that take a sensor name from a CLI flag or ROS parameter."""
    return SensorRig(kind=kind, fov_deg=fov_deg, range_m=range_m, mount_x_m=mount_x_m)
