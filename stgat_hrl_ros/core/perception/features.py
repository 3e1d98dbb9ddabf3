"""Eq. 1 node features and the rolling spatial-temporal graph history G_{t-T_h:t}.

The paper's feature vector per object is

    h = [x, y, phi, v^x, v^y, a^x, a^y, omega^x, omega^y, p]^T            (eq. 1)

Interpretation decisions (the paper gives names only):

* ``(wx, wy)``: a planar vehicle has a single yaw rate ``omega`` [rad/s]. We use the time
  derivative of its heading unit vector, ``d/dt (cos phi, sin phi) = omega * (-sin phi, cos phi)``
  [1/s]. It is wrap-free (no 2*pi jump, unlike phi), vanishes when driving straight, and rotates
  like a vector under a change of frame, so `to_ego_frame` can treat it exactly like velocity.
* ``p`` (driving direction): the vehicle's intended manoeuvre / turn signal, -1 right,
  0 straight or none, +1 left (OBJ_FIELDS "turn_signal"; EGO_FIELDS "turn_signal").

All quantities are SI, in the frame of the input (the ``map`` frame for `Observation`s).
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Deque, Sequence, Tuple

import numpy as np

from ..geometry import wrap_angle
from ..types import EGO, EGO_FIELDS, OBJ, OBJ_FIELDS

FEATURE_FIELDS = ("x", "y", "yaw", "vx", "vy", "ax", "ay", "wx", "wy", "p")


FEAT = {name: i for i, name in enumerate(FEATURE_FIELDS)}


N_FEATURES = len(FEATURE_FIELDS)


EGO_ID = -1  # graph row 0 is always the ego


_OBJ_COLS = [OBJ[k] for k in ("x", "y", "yaw", "vx", "vy", "ax", "ay")]


_EGO_COLS = [EGO[k] for k in ("x", "y", "yaw", "vx", "vy", "ax", "ay")]


def _check_finite(name: str, a: np.ndarray) -> None:
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or inf")


def _as_objects(objects: np.ndarray, name: str = "objects") -> np.ndarray:
    obj = np.asarray(objects, dtype=np.float64)
    if obj.ndim == 1 and obj.size == 0:
        obj = obj.reshape(0, len(OBJ_FIELDS))
    if obj.ndim != 2 or obj.shape[1] != len(OBJ_FIELDS):
        raise ValueError(f"{name} must have shape (N, {len(OBJ_FIELDS)}) (OBJ_FIELDS), got {obj.shape}")
    _check_finite(name, obj)
    return obj


def _as_ego(ego: np.ndarray) -> np.ndarray:
    e = np.asarray(ego, dtype=np.float64)
    if e.shape != (len(EGO_FIELDS),):
        raise ValueError(f"ego must have shape ({len(EGO_FIELDS)},) (EGO_FIELDS), got {e.shape}")
    _check_finite("ego", e)
    return e


def _assemble(kin: np.ndarray, yaw_rate: np.ndarray, signal: np.ndarray) -> np.ndarray:
    """kin (..., 7) = x..ay, yaw_rate (...,) [rad/s], signal (...,) -> (..., 10)."""
    out = np.empty(kin.shape[:-1] + (N_FEATURES,), dtype=np.float64)
    out[..., :7] = kin
    yaw = kin[..., 2]
    out[..., FEAT["wx"]] = -yaw_rate * np.sin(yaw)
    out[..., FEAT["wy"]] = yaw_rate * np.cos(yaw)
    out[..., FEAT["p"]] = np.clip(np.rint(signal), -1.0, 1.0)
    return out


def object_features(objects: np.ndarray) -> np.ndarray:
    """Eq. 1 features of object records.

    objects: (N, len(OBJ_FIELDS)) rows in OBJ_FIELDS layout.
    Returns (N, 10) float64 in FEATURE_FIELDS order: x, y [m], yaw [rad], vx, vy [m/s],
    ax, ay [m/s^2], wx, wy [1/s], p in {-1, 0, 1}.
    """
    obj = _as_objects(objects)
    return _assemble(obj[:, _OBJ_COLS], obj[:, OBJ["yaw_rate"]], obj[:, OBJ["turn_signal"]])


def ego_features(ego: np.ndarray) -> np.ndarray:
    """Eq. 1 features of the ego state vector (EGO_FIELDS layout) -> (10,) float64."""
    e = _as_ego(ego)
    return _assemble(e[_EGO_COLS], e[EGO["yaw_rate"]], e[EGO["turn_signal"]])


def to_ego_frame(feats: np.ndarray, ego_pose: Sequence[float], mask: np.ndarray | None = None) -> np.ndarray:
    """Express eq. 1 features in the ego frame at one instant (ST-GAT's rotation/translation invariance).

    feats: (..., 10) in FEATURE_FIELDS order, any frame F.  ego_pose: (x, y, yaw) of the ego in F
    [m, m, rad], or (..., 3) broadcastable against feats[..., 0] (e.g. (B, 1, 1, 3) for a batch
    (B, T_h, N, 10) of graphs, each in its own ego frame).
    Positions are translated and rotated by -yaw; yaw is shifted and wrapped; the vectors
    (vx, vy), (ax, ay), (wx, wy) are rotated only; p is unchanged.
    mask: optional bool array of the output's leading shape; rows where it is False are returned
    as zeros (absent frames stay zero-filled instead of becoming "-ego position").
    Returns a new float array of the broadcast shape (float32 in -> float32 out).
    """
    f = np.asarray(feats)
    if f.ndim < 1 or f.shape[-1] != N_FEATURES:
        raise ValueError(f"feats must have shape (..., {N_FEATURES}), got {f.shape}")
    pose = np.asarray(ego_pose, dtype=np.float64)
    if pose.ndim < 1 or pose.shape[-1] != 3:
        raise ValueError(f"ego_pose must be (x, y, yaw) or (..., 3), got shape {pose.shape}")
    _check_finite("ego_pose", pose)
    try:
        np.broadcast_shapes(pose.shape[:-1], f.shape[:-1])
    except ValueError:
        raise ValueError(f"ego_pose {pose.shape} does not broadcast against feats {f.shape}") from None
    dtype = f.dtype if np.issubdtype(f.dtype, np.floating) else np.float64
    f64 = f.astype(np.float64, copy=False)
    px, py, pyaw = pose[..., 0], pose[..., 1], pose[..., 2]
    c, s = np.cos(pyaw), np.sin(pyaw)
    out = np.broadcast_to(f64, np.broadcast_shapes(pose.shape[:-1], f.shape[:-1]) + (N_FEATURES,)).copy()

    def rot(i: int, j: int, dx=0.0, dy=0.0) -> None:
        # R(-yaw) @ (u - offset)
        u, v = f64[..., i] - dx, f64[..., j] - dy
        out[..., i] = c * u + s * v
        out[..., j] = -s * u + c * v

    rot(FEAT["x"], FEAT["y"], px, py)
    rot(FEAT["vx"], FEAT["vy"])
    rot(FEAT["ax"], FEAT["ay"])
    rot(FEAT["wx"], FEAT["wy"])
    out[..., FEAT["yaw"]] = wrap_angle(f64[..., FEAT["yaw"]] - pyaw)
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        if m.shape != out.shape[:-1]:
            raise ValueError(f"mask must have shape {out.shape[:-1]}, got {m.shape}")
        out[~m] = 0.0
    return out.astype(dtype, copy=False)


@dataclass
class Graph:
    """The ST-GAT input at time t (map frame).

    t: [s] time of the newest frame.  ids: (N,) int64, row 0 = ego (id -1), then ascending object id.
    feats: (T_h, N, 10) eq. 1 features, oldest frame first, newest (time t) last; zeros where absent.
    mask: (T_h, N) bool, True where the agent was observed at that frame.
    sizes: (N, 2) [length, width] in m, last known.
    """
    t: float
    ids: np.ndarray
    feats: np.ndarray
    mask: np.ndarray
    sizes: np.ndarray

    def __iter__(self):  # allows `ids, feats, mask, sizes = history.graph()`
        return iter((self.ids, self.feats, self.mask, self.sizes))

    @property
    def ego_pose(self) -> np.ndarray:
        """(x, y, yaw) of the ego at time t (map frame)."""
        return self.feats[-1, 0, :3].astype(np.float64)


class GraphHistory:
    """Rolling per-id history of eq. 1 features for the last T_h frames.

    push() once per frame with the ego state and the *visible* objects (after the sensor rig).
    An agent stays in the graph while it was seen in at least one of the last T_h frames; after
    T_h frames unseen it is dropped. If more than max_agents - 1 objects qualify, the ones nearest
    to the ego at the newest frame (unseen-now ones after all seen-now ones) are kept.
    Frames are assumed evenly spaced (dt of the caller); the history stores frames, not times.
    """

    def __init__(self, T_h: int = 10, max_agents: int = 64, dtype=np.float32):
        if int(T_h) < 1:
            raise ValueError(f"T_h must be >= 1, got {T_h}")
        if int(max_agents) < 1:
            raise ValueError(f"max_agents must be >= 1 (the ego), got {max_agents}")
        self.T_h = int(T_h)
        self.max_agents = int(max_agents)
        self.dtype = np.dtype(dtype)
        self._frames: Deque[Tuple[float, np.ndarray, np.ndarray, np.ndarray]] = deque(maxlen=self.T_h)

    def reset(self) -> None:
        self._frames.clear()

    def __len__(self) -> int:
        return len(self._frames)

    @property
    def t(self) -> float:
        return self._frames[-1][0] if self._frames else float("nan")

    def push(self, t: float, ego: np.ndarray, objects_visible: np.ndarray) -> None:
        """Append one frame. t [s] must not decrease; pushing the same t again replaces that frame."""
        t = float(t)
        if not np.isfinite(t):
            raise ValueError("t must be finite")
        e = _as_ego(ego)
        obj = _as_objects(objects_visible, "objects_visible")
        ids = obj[:, OBJ["id"]]
        if np.any(ids != np.rint(ids)) or np.any(ids < 0):
            raise ValueError("object ids must be non-negative integers (-1 is reserved for the ego)")
        ids = ids.astype(np.int64)
        if np.unique(ids).size != ids.size:
            raise ValueError("duplicate object ids in one frame")
        if self._frames:
            if t < self._frames[-1][0]:
                raise ValueError(f"t={t} is older than the last frame t={self._frames[-1][0]}; call reset()")
            if t == self._frames[-1][0]:
                self._frames.pop()
        order = np.argsort(ids, kind="stable")
        all_ids = np.concatenate([[EGO_ID], ids[order]])
        feats = np.concatenate([ego_features(e)[None], object_features(obj[order])], axis=0)
        sizes = np.concatenate(
            [[[e[EGO["length"]], e[EGO["width"]]]], obj[order][:, [OBJ["length"], OBJ["width"]]]], axis=0
        )
        self._frames.append((t, all_ids, feats, sizes))

    def graph(self) -> Graph:
        """Assemble G_{t-T_h:t}: see `Graph`. Frames before the first push are absent (mask False).
        All frames are scattered in one indexed assignment (a per-frame loop cost twice as much)."""
        if not self._frames:
            raise ValueError("GraphHistory is empty: push() at least one frame first")
        frames = list(self._frames)
        n_pad = self.T_h - len(frames)
        fid = np.concatenate([f[1] for f in frames])
        ids_all = np.unique(fid)  # sorted, -1 (ego) first
        selected = ids_all.size > self.max_agents
        if selected:
            ids_all = self._select(frames, ids_all)
        N = ids_all.size
        k = np.repeat(np.arange(n_pad, self.T_h), [f[1].size for f in frames])   # history row of each entry
        col = np.searchsorted(ids_all, fid)
        ff = np.concatenate([f[2] for f in frames])
        fs = np.concatenate([f[3] for f in frames])
        if selected:  # drop the entries of agents max_agents left out
            ok = (col < N) & (ids_all[np.minimum(col, N - 1)] == fid)
            k, col, ff, fs = k[ok], col[ok], ff[ok], fs[ok]
        feats = np.zeros((self.T_h, N, N_FEATURES), dtype=self.dtype)
        mask = np.zeros((self.T_h, N), dtype=bool)
        feats[k, col] = ff
        mask[k, col] = True
        sizes = np.zeros((N, 2), dtype=np.float64)
        u, last = np.unique(col[::-1], return_index=True)   # each agent's newest entry: last known size
        sizes[u] = fs[::-1][last]
        return Graph(t=frames[-1][0], ids=ids_all.astype(np.int64), feats=feats, mask=mask, sizes=sizes)

    def _select(self, frames, ids_all: np.ndarray) -> np.ndarray:
        """Keep ego + the (max_agents - 1) most relevant objects (seen now first, then nearest)."""
        last_seen = np.full(ids_all.size, -1)
        last_xy = np.zeros((ids_all.size, 2))
        for k, (_, fid, ff, _) in enumerate(frames):
            col = np.searchsorted(ids_all, fid)
            last_seen[col] = k
            last_xy[col] = ff[:, :2]
        ego_xy = frames[-1][2][0, :2]
        dist = np.hypot(*(last_xy - ego_xy).T)
        # lexsort: primary = more recent first, secondary = nearer first, tertiary = id
        key = np.lexsort((ids_all, dist, -last_seen))
        obj_rank = [i for i in key if ids_all[i] != EGO_ID][: self.max_agents - 1]
        return np.sort(np.concatenate([[EGO_ID], ids_all[obj_rank]]))
