"""Frenet frame along a route polyline: (x, y) <-> (s, d), heading and curvature along s.

Convention (REP-103): s [m] is arc length from the first vertex, d [m] is positive to the LEFT
of the direction of travel, heading [rad] is CCW from +x. Used for the planner state (eq. 5:
x^s, y^d), the tracking errors (eq. 6) and the trajectory generator.
"""
from __future__ import annotations

from typing import Optional, Tuple

import numpy as np

from .geometry import wrap_angle


class FrenetFrame:
    """Piecewise-linear reference line with smoothly interpolated heading.

    centerline: (M, 2) [m], M >= 2, consecutive points distinct. Heading at the vertices is the
    mean of the adjacent segment headings (unwrapped), interpolated linearly in s, so curvature
    is piecewise constant and finite on circular arcs sampled at ~1 m.
    """

    def __init__(self, centerline: np.ndarray):
        pts = np.asarray(centerline, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
            raise ValueError(f"centerline must have shape (M>=2, 2), got {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError("centerline contains NaN/inf")
        seg = np.diff(pts, axis=0)
        seg_len = np.hypot(seg[:, 0], seg[:, 1])
        keep = np.concatenate([[True], seg_len > 1e-9])  # drop duplicate vertices
        pts = pts[keep]
        if pts.shape[0] < 2:
            raise ValueError("centerline has fewer than 2 distinct points")
        seg = np.diff(pts, axis=0)
        self._seg_len = np.hypot(seg[:, 0], seg[:, 1])
        self._seg_dir = seg / self._seg_len[:, None]
        self.points = pts
        self.s_vertices = np.concatenate([[0.0], np.cumsum(self._seg_len)])
        seg_heading = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
        vh = np.empty(pts.shape[0])
        vh[0], vh[-1] = seg_heading[0], seg_heading[-1]
        vh[1:-1] = 0.5 * (seg_heading[:-1] + seg_heading[1:])
        self._vertex_heading = vh
        ds = np.diff(self.s_vertices)
        self._vertex_curv_seg = np.diff(vh) / ds  # curvature on each segment [1/m]

    @property
    def length(self) -> float:
        """Total arc length [m]."""
        return float(self.s_vertices[-1])

    # -- projections ----------------------------------------------------------------------
    def to_frenet(self, xy: np.ndarray, s_hint: Optional[float] = None,
                  window: Tuple[float, float] = (-15.0, 40.0)) -> Tuple[np.ndarray, np.ndarray]:
        """Project point(s) (..., 2) onto the line. Returns (s, d), each of shape (...).

        s_hint restricts the search to segments within [s_hint + window[0], s_hint + window[1]]
        so a route that passes near itself (a ring) projects onto the right branch.
        Points beyond the ends are extrapolated along the end segments (s < 0 or s > length).
        """
        xy = np.asarray(xy, dtype=np.float64)
        flat = xy.reshape(-1, 2)
        a = self.points[:-1]
        lo, hi = 0, a.shape[0]
        if s_hint is not None:
            lo = max(0, int(np.searchsorted(self.s_vertices, s_hint + window[0])) - 1)
            hi = min(a.shape[0], int(np.searchsorted(self.s_vertices, s_hint + window[1])) + 1)
            if hi <= lo:
                lo, hi = 0, a.shape[0]
        a = a[lo:hi]
        u = self._seg_dir[lo:hi]
        L = self._seg_len[lo:hi]
        rel = flat[:, None, :] - a[None, :, :]                          # (P, S, 2)
        t = np.einsum("psk,sk->ps", rel, u)                             # along-segment coord
        n_seg = a.shape[0]
        tc = np.clip(t, 0.0, L[None, :])
        # let the first/last segment extrapolate so off-end points get s<0 / s>length
        if lo == 0:
            tc[:, 0] = np.minimum(t[:, 0], L[0])
        if hi == self.points.shape[0] - 1:
            tc[:, n_seg - 1] = np.maximum(t[:, n_seg - 1], 0.0)
        proj = a[None] + tc[..., None] * u[None]
        dist2 = np.sum((flat[:, None, :] - proj) ** 2, axis=-1)
        k = np.argmin(dist2, axis=1)
        idx = np.arange(flat.shape[0])
        tk = tc[idx, k]
        s = self.s_vertices[lo + k] + tk
        rk = rel[idx, k]
        uk = u[k]
        d = uk[:, 0] * rk[:, 1] - uk[:, 1] * rk[:, 0]                  # cross(u, p - a): left +
        return s.reshape(xy.shape[:-1]), d.reshape(xy.shape[:-1])

    def heading_at(self, s) -> np.ndarray:
        """Reference heading [rad] at arc length s (clamped to the line), wrapped to [-pi, pi)."""
        return wrap_angle(np.interp(s, self.s_vertices, self._vertex_heading))

    def curvature_at(self, s) -> np.ndarray:
        """Curvature [1/m] at arc length s (left turn positive)."""
        s = np.asarray(s, dtype=np.float64)
        k = np.clip(np.searchsorted(self.s_vertices, s, side="right") - 1, 0, len(self._vertex_curv_seg) - 1)
        return self._vertex_curv_seg[k]

    def point_at(self, s) -> np.ndarray:
        """(..., 2) position on the line at arc length s; extrapolates linearly beyond the ends."""
        s = np.asarray(s, dtype=np.float64)
        k = np.clip(np.searchsorted(self.s_vertices, s, side="right") - 1, 0, len(self._seg_len) - 1)
        t = s - self.s_vertices[k]
        return self.points[k] + t[..., None] * self._seg_dir[k]

    def to_cartesian(self, s, d) -> np.ndarray:
        """(..., 2) map position of Frenet coordinates (s, d)."""
        s = np.asarray(s, dtype=np.float64)
        d = np.asarray(d, dtype=np.float64)
        base = self.point_at(s)
        h = np.interp(s, self.s_vertices, self._vertex_heading)
        normal = np.stack([-np.sin(h), np.cos(h)], axis=-1)
        return base + d[..., None] * normal


class RouteFollower:
    """The ego's arc length along its route, frame after frame: FrenetFrame.to_frenet with the last
    position as the hint (a route that passes near itself, a ring, projects onto the right branch).
    Asked again for the same position it answers without projecting, so stages that share one
    follower (the StallBreaker and the YieldGate in one controller step) project once. Everything
    that follows the ego along its route uses one: the planners, the shields, the risk stage's
    crossing check, the baselines, the flat policy's observation and the bridge's MRM."""

    def __init__(self, centerline: np.ndarray):
        self.frame = FrenetFrame(centerline)
        self._s: Optional[float] = None
        self._d = 0.0
        self._xy: Optional[np.ndarray] = None

    def sd(self, xy: np.ndarray) -> Tuple[float, float]:
        """([m] arc length, [m] lateral offset, left +) of position xy (2,)."""
        xy = np.asarray(xy, dtype=np.float64)
        if self._xy is None or not np.array_equal(xy, self._xy):
            s, d = self.frame.to_frenet(xy, s_hint=self._s)
            self._s, self._d, self._xy = float(s), float(d), xy.copy()
        return self._s, self._d

    def s(self, xy: np.ndarray) -> float:
        """[m] arc length of position xy (2,)."""
        return self.sd(xy)[0]
