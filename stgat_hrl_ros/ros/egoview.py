"""The ego camera image a person can read: heading-up around the ego (ego at the lower centre,
its heading pointing up), the sensor's field of view drawn as a wedge out to its range, every
vehicle as its box, the ones the sensor rig sees (core.perception.sensor.SensorRig.visible, the
perception stage's own test) filled, the others outlined, the route centreline if given.
numpy + OpenCV only; what /sim/camera/image shows with camera_view:=ego (the bridge's default).
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from ..core.types import EGO, OBJ

# colours (RGB)
BACKGROUND = (32, 34, 38)
GRID = (52, 55, 60)
ROUTE = (90, 140, 220)
FOV = (70, 90, 70)
FOV_EDGE = (120, 200, 120)
SEEN = (250, 190, 40)
UNSEEN = (150, 150, 150)
EGO_COLOUR = (60, 200, 255)


def render_ego_view(ego: np.ndarray, objects: np.ndarray, rig, width: int = 320, height: int = 240,
                    metres_per_px: Optional[float] = None, route_xy: Optional[np.ndarray] = None) -> np.ndarray:
    """(height, width, 3) uint8 RGB. ego: EGO_FIELDS; objects: (N, OBJ_FIELDS); rig: a SensorRig
    (kind, fov_deg, range_m, mount_x_m). metres_per_px: default fits the rig's range in the view
    height (ego at 3/4 of the height). route_xy: (K, 2) map-frame polyline."""
    import cv2

    e = np.asarray(ego, dtype=np.float64)
    obj = np.asarray(objects, dtype=np.float64).reshape(-1, len(OBJ))
    img = np.empty((height, width, 3), dtype=np.uint8)
    img[:] = BACKGROUND
    origin = np.array([width / 2.0, height * 0.75])      # ego centre in pixels
    mpp = float(metres_per_px) if metres_per_px else view_scale(rig, height)
    ex, ey, yaw = e[EGO["x"]], e[EGO["y"]], e[EGO["yaw"]]
    c, s = np.cos(yaw), np.sin(yaw)

    def to_px(xy: np.ndarray) -> np.ndarray:
        """map-frame (…, 2) -> pixel (…, 2): ego frame x forward = up, y left = left."""
        d = np.asarray(xy, dtype=np.float64) - (ex, ey)
        fx = c * d[..., 0] + s * d[..., 1]
        fy = -s * d[..., 0] + c * d[..., 1]
        return np.stack([origin[0] - fy / mpp, origin[1] - fx / mpp], axis=-1)

    # a 10 m grid, heading-up (so it turns with the ego)
    r = max(width, height) * mpp
    for k in np.arange(np.floor((ex - r) / 10) * 10, ex + r, 10.0):
        a, b = to_px(np.array([[k, ey - r], [k, ey + r]]))
        cv2.line(img, tuple(int(v) for v in a), tuple(int(v) for v in b), GRID, 1)
    for k in np.arange(np.floor((ey - r) / 10) * 10, ey + r, 10.0):
        a, b = to_px(np.array([[ex - r, k], [ex + r, k]]))
        cv2.line(img, tuple(int(v) for v in a), tuple(int(v) for v in b), GRID, 1)

    # field of view: a filled wedge from the mount point to the range
    mount = to_px(rig.mount(e))
    rad = rig.range_m / mpp
    if rig.kind == "surround" or rig.fov_deg >= 360.0:
        overlay = img.copy()
        cv2.circle(overlay, tuple(int(v) for v in mount), int(rad), FOV, -1)
        cv2.addWeighted(overlay, 0.45, img, 0.55, 0, img)
        cv2.circle(img, tuple(int(v) for v in mount), int(rad), FOV_EDGE, 1)
    else:
        half = np.deg2rad(rig.fov_deg) / 2.0
        ang = np.linspace(-half, half, 33)            # bearing, 0 = straight ahead (up)
        arc = np.stack([mount[0] - rad * np.sin(ang), mount[1] - rad * np.cos(ang)], axis=1)
        poly = np.vstack([mount, arc]).astype(np.int32)
        overlay = img.copy()
        cv2.fillPoly(overlay, [poly], FOV)
        cv2.addWeighted(overlay, 0.45, img, 0.55, 0, img)
        cv2.polylines(img, [poly], True, FOV_EDGE, 1, cv2.LINE_AA)

    if route_xy is not None and len(route_xy) > 1:
        pts = to_px(np.asarray(route_xy, dtype=np.float64)[:, :2]).astype(np.int32)
        cv2.polylines(img, [pts], False, ROUTE, 2, cv2.LINE_AA)

    def box(x, y, th, length, wid):
        hl, hw = length / 2.0, wid / 2.0
        corners = np.array([[hl, hw], [hl, -hw], [-hl, -hw], [-hl, hw]])
        ct, st = np.cos(th), np.sin(th)
        xy = np.stack([x + ct * corners[:, 0] - st * corners[:, 1], y + st * corners[:, 0] + ct * corners[:, 1]], 1)
        return to_px(xy).astype(np.int32)

    seen = rig.visible(e, obj) if len(obj) else np.zeros(0, dtype=bool)
    for row, v in zip(obj, seen):
        p = box(row[OBJ["x"]], row[OBJ["y"]], row[OBJ["yaw"]], row[OBJ["length"]], row[OBJ["width"]])
        if v:
            cv2.fillPoly(img, [p], SEEN)
        else:
            cv2.polylines(img, [p], True, UNSEEN, 1)
    p = box(ex, ey, yaw, e[EGO["length"]], e[EGO["width"]])
    cv2.fillPoly(img, [p], EGO_COLOUR)
    nose = to_px(np.array([ex + c * e[EGO["length"]] / 2, ey + s * e[EGO["length"]] / 2]))
    cv2.circle(img, tuple(int(v) for v in nose), 2, (255, 255, 255), -1)
    cv2.putText(img, f"seen {int(seen.sum())}/{len(obj)}  {rig.kind} {rig.fov_deg:g} deg",
                (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (230, 230, 230), 1, cv2.LINE_AA)
    return img


def view_scale(rig, height: int) -> float:
    """[m/px] the default scale: the rig's range (+ 5 m) in the 3/4 of the height ahead of the ego."""
    return (rig.range_m + 5.0) / (height * 0.75)


def camera_info(stamp_ns: int, width: int, height: int, metres_per_px: float, frame: str = "sim_camera"):
    """sensor_msgs/CameraInfo of the heading-up view: an orthographic top-down camera, so K holds
    the pixel scale (fx = fy = 1 / metres_per_px at unit depth) and the principal point at the ego
    (width/2, 3/4 height); no distortion. metres_per_px 0: the scale is unknown (the map render):
    K is all zero, the uncalibrated camera of sensor_msgs/CameraInfo."""
    from sensor_msgs.msg import CameraInfo

    from .codecs.primitives import make_header

    f = 1.0 / float(metres_per_px) if metres_per_px > 0 else 0.0
    cx, cy = width / 2.0, height * 0.75
    m = CameraInfo(header=make_header(stamp_ns, frame), height=int(height), width=int(width),
                   distortion_model="plumb_bob")
    m.d = [0.0] * 5
    if f > 0:
        m.k = [f, 0.0, cx, 0.0, f, cy, 0.0, 0.0, 1.0]
        m.p = [f, 0.0, cx, 0.0, 0.0, f, cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    m.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    return m
