"""Trajectory data for the ST-GAT: episode recordings (npz) and training samples.

Episode file  `<DIR>/<split>/<scenario>_s<seed>.npz`  (one simulator episode, ground truth,
map frame, REP-103, SI units; written by `stgat-hrl collect`):

    t          (F,)          float64  sim time of each frame [s], F frames, dt = 0.1 s apart
    ego        (F, 13)       float64  ego state, core.types.EGO_FIELDS layout
    obj        (F, M, 12)    float64  every other vehicle, core.types.OBJ_FIELDS layout; M = number
                                      of distinct vehicle ids in the episode; NaN where absent
    obj_valid  (F, M)        bool     vehicle m exists in the simulation at frame f
    obj_ids    (M,)          int64    the vehicles' ids (column order of obj / obj_valid)
    meta       ()            str      JSON: scenario, seed, policy, dt, outcome, split, format

Split by seed range (the project's protocol, config.py): seed < 50000 -> "train",
50000 <= seed < 100000 -> "val", seed >= 100000 -> "test". (Data sets collected before this rule
were split by seed % 10: 9 -> test, 8 -> val; stgat_default.pt's manifest lists its seeds.)
`predict-eval` runs on fresh test-range seeds that never went into any split.

Training sample (`build_samples`, one per recorded frame t with a full T_h history window):

    feats    (S, T_h, N, 10)  float32  eq. 1 features (core.perception.features) map frame, node 0 = ego,
                                       then the nearest other vehicles within `radius` of the ego
                                       at t (surround visibility, the graph perception produces
                                       with a surround rig); zeros where absent
    mask     (S, T_h, N)      bool     ground-truth history mask (vehicle existed at that frame;
                                       with `sensor=` also: visible through that sensor rig)
    fut      (S, N, T_f, 3)   float32  ground-truth future [x, y, yaw] at t+dt .. t+T_f dt
    fut_mask (S, N, T_f)      bool     future frame exists (vehicles leave the simulation)
    scen     (S,)             int8     index into SCENARIO_CODES
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Dict, Iterable, List

import numpy as np

from ...config import TEST_SEED_START, VALIDATION_SEED_START
from ..perception.features import ego_features, object_features
from ..types import DT, EGO, OBJ, OBJ_FIELDS, T_F, T_H

FORMAT = "stgat_hrl_ros.prediction_episode/1"


SPLITS = ("train", "val", "test")


SCENARIO_CODES = ("roundabout", "fiveway", "synthetic")




def split_of(seed: int) -> str:
    """train < VALIDATION_SEED_START <= val < TEST_SEED_START <= test (config.py)."""
    s = int(seed)
    if s < 0:
        raise ValueError(f"seeds are >= 0, got {s}")
    return "test" if s >= TEST_SEED_START else ("val" if s >= VALIDATION_SEED_START else "train")


def frames_to_arrays(frames: List) -> Dict:
    """Observations (t, ego, objects) -> the id-indexed episode arrays."""
    ids = sorted({int(i) for o in frames for i in np.asarray(o.objects).reshape(-1, len(OBJ_FIELDS))[:, OBJ["id"]]})
    col = {i: k for k, i in enumerate(ids)}
    F, M = len(frames), len(ids)
    obj = np.full((F, M, len(OBJ_FIELDS)), np.nan)
    valid = np.zeros((F, M), dtype=bool)
    for f, o in enumerate(frames):
        rows = np.asarray(o.objects, dtype=np.float64).reshape(-1, len(OBJ_FIELDS))
        if len(rows):
            c = np.array([col[int(i)] for i in rows[:, OBJ["id"]]])
            obj[f, c] = rows
            valid[f, c] = True
    return dict(t=np.array([float(o.t) for o in frames]), ego=np.stack([np.asarray(o.ego, np.float64) for o in frames]),
                obj=obj, obj_valid=valid, obj_ids=np.array(ids, dtype=np.int64))


def save_episode(path, rec: Dict) -> None:
    import io

    from stgat_hrl_ros.core.files import atomic_write_bytes

    buf = io.BytesIO()
    np.savez_compressed(buf, t=rec["t"], ego=rec["ego"], obj=rec["obj"], obj_valid=rec["obj_valid"],
                        obj_ids=rec["obj_ids"], meta=np.array(json.dumps(rec["meta"])))
    atomic_write_bytes(path, buf.getvalue())


def load_episode(path) -> Dict:
    with np.load(path, allow_pickle=False) as z:
        rec = {k: z[k] for k in ("t", "ego", "obj", "obj_valid", "obj_ids")}
        rec["meta"] = json.loads(str(z["meta"]))
    if rec["meta"].get("format") != FORMAT:
        raise ValueError(f"{path}: not a prediction episode file (format {rec['meta'].get('format')!r})")
    return rec


def episode_paths(data_dir, split: str) -> List[Path]:
    return sorted((Path(data_dir) / split).glob("*.npz"))


# ------------------------------------------------------------------------------------------------
# samples
def episode_features(rec: Dict):
    """-> ego_f (F, 10), obj_f (F, M, 10) eq. 1 features (zeros where absent), obj_valid (F, M)."""
    F, M = rec["obj_valid"].shape
    ego_f = np.stack([ego_features(e) for e in rec["ego"]])
    o = np.nan_to_num(rec["obj"].reshape(F * M, -1), nan=0.0)
    obj_f = object_features(o).reshape(F, M, 10)
    obj_f[~rec["obj_valid"]] = 0.0
    return ego_f, obj_f, rec["obj_valid"]


def build_samples(rec: Dict, T_h: int = T_H, T_f: int = T_F, stride: int = 1, radius: float = 50.0,
                  max_nodes: int = 16, sensor=None, need_future: bool = False) -> Dict:
    """Training / evaluation samples of one episode (see module docstring). `sensor`: an optional
    core.perception.sensor.SensorRig; then a vehicle is in the graph when visible at t, and its history mask is
    'existed and visible'. need_future: only frames with a full T_f future of the ego."""
    ego_f, obj_f, valid = episode_features(rec)
    F, M = valid.shape
    vis = valid.copy()
    if sensor is not None:
        for f in range(F):
            if valid[f].any():
                rows = np.nan_to_num(rec["obj"][f], nan=0.0)
                vis[f] = valid[f] & sensor.visible(rec["ego"][f], rows)
    scen = SCENARIO_CODES.index(rec["meta"].get("scenario", "synthetic")) if rec["meta"].get("scenario") in SCENARIO_CODES else 2
    last = F - 1 - (T_f if need_future else 1)
    ts = list(range(T_h - 1, last + 1, stride))
    S, N = len(ts), max_nodes
    feats = np.zeros((S, T_h, N, 10), np.float32)
    mask = np.zeros((S, T_h, N), bool)
    fut = np.zeros((S, N, T_f, 3), np.float32)
    fmask = np.zeros((S, N, T_f), bool)
    keep = np.zeros(S, bool)
    for s, t in enumerate(ts):
        d = np.hypot(obj_f[t, :, 0] - ego_f[t, 0], obj_f[t, :, 1] - ego_f[t, 1])
        cand = np.flatnonzero(vis[t] & (d <= radius))
        cand = cand[np.argsort(d[cand], kind="stable")][: N - 1]
        hs = slice(t - T_h + 1, t + 1)
        feats[s, :, 0] = ego_f[hs]
        mask[s, :, 0] = True
        k = len(cand)
        feats[s, :, 1:1 + k] = obj_f[hs][:, cand]
        mask[s, :, 1:1 + k] = vis[hs][:, cand]
        fe = min(F, t + 1 + T_f)
        n_f = fe - (t + 1)
        if n_f > 0:
            fut[s, 0, :n_f] = ego_f[t + 1:fe, :3]
            fmask[s, 0, :n_f] = True
            fut[s, 1:1 + k, :n_f] = np.transpose(obj_f[t + 1:fe][:, cand, :3], (1, 0, 2))
            fmask[s, 1:1 + k, :n_f] = valid[t + 1:fe][:, cand].T
        keep[s] = True
    feats[~mask] = 0.0
    return dict(feats=feats[keep], mask=mask[keep], fut=fut[keep], fut_mask=fmask[keep],
                scen=np.full(int(keep.sum()), scen, np.int8))


def concat_samples(parts: Iterable[Dict]) -> Dict:
    parts = [p for p in parts if len(p["feats"])]
    if not parts:
        raise ValueError("no samples")
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def load_split(data_dir, split: str, **kw) -> Dict:
    paths = episode_paths(data_dir, split)
    if not paths:
        raise FileNotFoundError(f"no episodes under {Path(data_dir) / split}")
    return concat_samples(build_samples(load_episode(p), **kw) for p in paths)


# ------------------------------------------------------------------------------------------------
# synthetic episodes (tests, and development before the simulator exists)
def synthetic_episode(seed: int, frames: int = 120, n_vehicles: int = 8, dt: float = DT) -> Dict:
    """Vehicles on a ring (R = 25 m) and on straight lanes with smoothly varying speed; the ego
    circles the ring too. Exact kinematics, so eq. 1 fields are consistent."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames) * dt
    M = n_vehicles

    def kin(x, y):
        vx, vy = np.gradient(x, dt), np.gradient(y, dt)
        ax, ay = np.gradient(vx, dt), np.gradient(vy, dt)
        yaw = np.unwrap(np.arctan2(vy, vx))
        w = np.gradient(yaw, dt)
        return np.stack([x, y, np.arctan2(np.sin(yaw), np.cos(yaw)), vx, vy, ax, ay, w], -1)

    R = 25.0
    def ring(phase, speed):
        ang = phase + np.cumsum(speed) * dt / R
        return R * np.cos(ang), R * np.sin(ang)

    ego_speed = 6.0 + 0.5 * np.sin(t * 0.3)
    ex, ey = ring(rng.uniform(0, 2 * np.pi), ego_speed)
    k = kin(ex, ey)
    ego = np.zeros((frames, 13))
    ego[:, [EGO[n] for n in ("x", "y", "yaw", "vx", "vy", "ax", "ay", "yaw_rate")]] = k
    ego[:, EGO["speed"]] = np.hypot(k[:, 3], k[:, 4])
    ego[:, EGO["length"]], ego[:, EGO["width"]] = 5.0, 2.0
    obj = np.full((frames, M, len(OBJ_FIELDS)), np.nan)
    valid = np.zeros((frames, M), bool)
    for m in range(M):
        v0 = rng.uniform(3, 9)
        spd = np.clip(v0 + rng.uniform(-1, 1) * np.sin(t * rng.uniform(0.2, 0.6) + rng.uniform(0, 6)), 0.5, None)
        if m % 2 == 0:
            x, y = ring(rng.uniform(0, 2 * np.pi), spd)
            sig = 1.0
        else:
            th = rng.uniform(-np.pi, np.pi)
            s0 = rng.uniform(-60, 10)
            s = s0 + np.cumsum(spd) * dt
            off = rng.uniform(-30, 30)
            x = s * np.cos(th) - off * np.sin(th)
            y = s * np.sin(th) + off * np.cos(th)
            sig = 0.0
        kk = kin(x, y)
        obj[:, m, OBJ["id"]] = m
        obj[:, m, [OBJ[n] for n in ("x", "y", "yaw", "vx", "vy", "ax", "ay", "yaw_rate")]] = kk
        obj[:, m, OBJ["length"]], obj[:, m, OBJ["width"]] = 5.0, 2.0
        obj[:, m, OBJ["turn_signal"]] = sig
        a, b = sorted(rng.integers(0, frames, 2))
        if b - a < 20:
            a, b = 0, frames
        valid[a:b, m] = True
    obj[~valid] = np.nan
    return dict(t=t, ego=ego, obj=obj, obj_valid=valid, obj_ids=np.arange(M, dtype=np.int64),
                meta=dict(scenario="synthetic", seed=int(seed), policy="synthetic", dt=dt, outcome=None,
                          split=split_of(seed), format=FORMAT))


