"""Kinematic prediction baselines: constant velocity (CV) and constant turn rate and velocity (CTRV).

Both take the eq. 1 graph history the perception stage produces and extrapolate every node from
its *latest valid* frame, vectorised over agents (no Python loop over agents):

    feats_hist : (T_h, N, 10) float, map frame, feature order FEAT_FIELDS
                 [x, y, yaw, vx, vy, ax, ay, wx, wy, p] with (wx, wy) = omega * (-sin yaw, cos yaw)
    mask       : (T_h, N) bool, True where node n was observed at history frame k
                 (k = T_h - 1 is the current time t)
    returns    : (N, T_f, 3) float64 [x, y, yaw] at t + dt, ..., t + T_f * dt (map frame)

A node whose latest valid frame is older than t is extrapolated over the extra gap too, so row k of
the output is always the state at t + (k + 1) dt. A node never observed (all-False mask column) is
returned as NaN: there is nothing to extrapolate from.
"""
from __future__ import annotations

import numpy as np

FEAT_FIELDS = ("x", "y", "yaw", "vx", "vy", "ax", "ay", "wx", "wy", "p")


N_FEATS = len(FEAT_FIELDS)


# CTRV yaw-rate estimate: median over the last few valid frames, clipped to what a road vehicle
# can do; below MIN_SPEED the heading of the velocity vector is meaningless, so the turn rate is 0.
CTRV_WINDOW = 3


MAX_YAW_RATE = 1.0  # [rad/s]


MIN_SPEED = 0.5     # [m/s]


class PredictorInputError(ValueError):
    """Raised on feats/mask arrays of the wrong shape or type."""


def _check(feats_hist, mask, T_f: int, dt: float):
    feats = np.asarray(feats_hist, dtype=np.float64)
    if feats.ndim != 3 or feats.shape[2] != N_FEATS:
        raise PredictorInputError(
            f"feats_hist must be (T_h, N, {N_FEATS}) [{', '.join(FEAT_FIELDS)}], got shape {feats.shape}")
    m = np.asarray(mask)
    if m.shape != feats.shape[:2]:
        raise PredictorInputError(f"mask must be (T_h, N) = {feats.shape[:2]}, got shape {m.shape}")
    if m.dtype != np.bool_:
        if not np.all((m == 0) | (m == 1)):
            raise PredictorInputError("mask must be boolean (or 0/1)")
        m = m.astype(bool)
    if int(T_f) != T_f or T_f < 1:
        raise PredictorInputError(f"T_f must be a positive integer, got {T_f!r}")
    if not (dt > 0):
        raise PredictorInputError(f"dt must be > 0, got {dt!r}")
    if feats.shape[0] < 1:
        raise PredictorInputError("feats_hist needs at least one history frame")
    return feats, m, int(T_f)


def _latest(feats: np.ndarray, mask: np.ndarray):
    """Index of the latest valid frame per node, its feature row, the age [frames] and validity."""
    T_h, N = mask.shape
    rev = mask[::-1]
    any_valid = rev.any(axis=0)
    idx = T_h - 1 - np.argmax(rev, axis=0)          # last True along time
    last = feats[idx, np.arange(N)]                    # (N, 10)
    age = (T_h - 1 - idx).astype(np.float64)           # 0 when observed at t
    return idx, last, age, any_valid


def predict_cv(feats_hist, mask, T_f: int = 30, dt: float = 0.1) -> np.ndarray:
    """Constant velocity: position moves with the latest (vx, vy); yaw stays constant."""
    feats, m, T_f = _check(feats_hist, mask, T_f, dt)
    _, last, age, ok = _latest(feats, m)
    tau = (np.arange(1, T_f + 1)[None, :] + age[:, None]) * dt  # (N, T_f) seconds since last seen
    out = np.empty((feats.shape[1], T_f, 3))
    out[:, :, 0] = last[:, None, 0] + last[:, None, 3] * tau
    out[:, :, 1] = last[:, None, 1] + last[:, None, 4] * tau
    out[:, :, 2] = last[:, None, 2]
    out[~ok] = np.nan
    return out


def estimate_yaw_rate(feats: np.ndarray, mask: np.ndarray, window: int = CTRV_WINDOW) -> np.ndarray:
    """Robust per-node yaw rate [rad/s]: median of the eq. 1 turn rate omega = (wx, wy) . (-sin, cos)
    over the last `window` valid frames, clipped to +-MAX_YAW_RATE; 0 for slow nodes."""
    feats = np.asarray(feats, dtype=np.float64)
    mask = np.asarray(mask, dtype=bool)
    yaw = feats[..., 2]
    omega = -np.sin(yaw) * feats[..., 7] + np.cos(yaw) * feats[..., 8]   # (T_h, N)
    # keep only the last `window` valid frames of each node
    rank_from_end = np.cumsum(mask[::-1], axis=0)[::-1]   # 1 at the latest valid frame
    use = mask & (rank_from_end <= window)
    vals = np.where(use, omega, np.nan)
    with np.errstate(all="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            w = np.nanmedian(vals, axis=0)
    w = np.nan_to_num(w, nan=0.0)
    return np.clip(w, -MAX_YAW_RATE, MAX_YAW_RATE)


def ctrv_offset(v, th0, w, tau, straight_eps: float = 1e-4):
    """Constant turn rate and velocity from heading th0 [rad] at speed v [m/s] and turn rate
    w [rad/s] for tau [s] (arrays broadcast): displacement (dx, dy) [m] and final heading [rad]; a
    straight line where |w| < straight_eps. The one CTRV arc of the package (predict_ctrv, the
    baselines' rollouts, sensor.coast_objects)."""
    th = th0 + w * tau
    straight = np.abs(w) < straight_eps
    w_safe = np.where(straight, 1.0, w)
    dx = np.where(straight, v * np.cos(th0) * tau, v / w_safe * (np.sin(th) - np.sin(th0)))
    dy = np.where(straight, v * np.sin(th0) * tau, v / w_safe * (np.cos(th0) - np.cos(th)))
    return dx, dy, th


def predict_ctrv(feats_hist, mask, T_f: int = 30, dt: float = 0.1) -> np.ndarray:
    """Constant turn rate and velocity: speed |v| and yaw rate omega held from the latest valid
    frame; the path is a circular arc (straight line when |omega| ~ 0)."""
    feats, m, T_f = _check(feats_hist, mask, T_f, dt)
    _, last, age, ok = _latest(feats, m)
    w = estimate_yaw_rate(feats, m)
    speed = np.hypot(last[:, 3], last[:, 4])
    slow = speed < MIN_SPEED
    w = np.where(slow, 0.0, w)
    # direction of travel: velocity heading (includes slip); the body yaw when (nearly) stopped
    th0 = np.where(slow, last[:, 2], np.arctan2(last[:, 4], last[:, 3]))
    tau = (np.arange(1, T_f + 1)[None, :] + age[:, None]) * dt     # (N, T_f)
    dx, dy, _ = ctrv_offset(speed[:, None], th0[:, None], w[:, None], tau)
    out = np.empty((feats.shape[1], T_f, 3))
    out[:, :, 0] = last[:, None, 0] + dx
    out[:, :, 1] = last[:, None, 1] + dy
    out[:, :, 2] = last[:, None, 2] + w[:, None] * tau
    out[~ok] = np.nan
    return out


PREDICTORS = {"cv": predict_cv, "ctrv": predict_ctrv}
