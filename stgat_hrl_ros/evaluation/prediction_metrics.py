"""Trajectory-prediction metrics (behind `stgat-hrl predict-eval` and `stgat-hrl bench predictor`):
ADE / FDE at 1, 2, 3 s of stgat, cv and ctrv on held-out simulated seeds, and the ST-GAT
inference time per frame (on real frames, and on synthetic scenes of 8..64 agents against a
straightforward eager-torch reference)."""
from __future__ import annotations

import os
import time
from dataclasses import asdict
from pathlib import Path
from typing import Dict, Optional, Sequence

import numpy as np

from ..config import TEST_SEED_START

HORIZONS_S = (1.0, 2.0, 3.0)
DEFAULT_EVAL_SEED_START = TEST_SEED_START


def threads(n: int = 1) -> None:
    """Run torch (and OpenMP) on `n` threads: the timings are quoted for one CPU thread."""
    import torch

    torch.set_num_threads(n)
    os.environ.setdefault("OMP_NUM_THREADS", str(n))


def displacement_metrics(pred: np.ndarray, gt: np.ndarray, dt: float = 0.1) -> Dict[str, float]:
    """pred, gt (K, T_f, >=2) -> ADE/FDE at 1, 2, 3 s (means over the K agent-frames)."""
    err = np.hypot(pred[..., 0] - gt[..., 0], pred[..., 1] - gt[..., 1])
    out = {}
    for h in HORIZONS_S:
        k = int(round(h / dt))
        if k > err.shape[1]:
            continue
        out[f"ade_{h:g}s"] = float(np.mean(err[:, :k])) if len(err) else float("nan")
        out[f"fde_{h:g}s"] = float(np.mean(err[:, k - 1])) if len(err) else float("nan")
    return out


def evaluate_predictors(S: Dict, predictor=None, T_f: int = 30, dt: float = 0.1) -> Dict:
    """cv / ctrv / stgat on samples S: agents (rows >= 1) observed at t with a full T_f future."""
    from ..core.prediction.kinematic import predict_ctrv, predict_cv

    sel = S["mask"][:, -1, :].copy()
    sel[:, 0] = False
    sel &= S["fut_mask"].all(axis=2)
    gt = S["fut"][sel]
    preds = {"cv": [], "ctrv": []}
    for s in range(len(S["feats"])):
        if not sel[s].any():
            continue
        for name, fn in (("cv", predict_cv), ("ctrv", predict_ctrv)):
            preds[name].append(fn(S["feats"][s], S["mask"][s], T_f=T_f, dt=dt)[sel[s]])
    res = {"agents_frames": int(sel.sum()), "frames": int(sel.any(axis=1).sum())}
    for name in ("cv", "ctrv"):
        res[name] = displacement_metrics(np.concatenate(preds[name]) if preds[name] else np.zeros((0, T_f, 3)), gt, dt)
    if predictor is not None:
        out = []
        for i in range(0, len(S["feats"]), 256):
            traj, _ = predictor.predict_batch(S["feats"][i:i + 256], S["mask"][i:i + 256])
            out.append(traj[sel[i:i + 256]])
        res["stgat"] = displacement_metrics(np.concatenate(out), gt, dt)
    return res


def time_predictor(predictor, S: Dict, n: int = 300) -> Dict:
    """ms per single-frame predict() on real frames (one thread)."""
    idx = np.linspace(0, len(S["feats"]) - 1, min(n, len(S["feats"]))).astype(int)
    for i in idx[:20]:
        predictor.predict(S["feats"][i], S["mask"][i])
    ts, cpu = [], []
    for i in idx:
        t0, c0 = time.perf_counter(), time.thread_time()
        predictor.predict(S["feats"][i], S["mask"][i])
        ts.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.thread_time() - c0) * 1e3)
    ts, cpu = np.array(ts), np.array(cpu)
    return {"mean_ms": float(ts.mean()), "p50_ms": float(np.median(ts)), "p95_ms": float(np.percentile(ts, 95)),
            "cpu_p50_ms": float(np.median(cpu)), "frames": int(len(ts)),
            "mean_agents": float(S["mask"][idx, -1].sum(axis=1).mean()),
            "note": "wall clock incl. prepare + network + map-frame output, one thread; cpu_* = thread CPU time"}


class SeenSeedsError(ValueError):
    """predict-eval seeds that the weights' manifest lists as training / validation data."""


def predict_eval(scenario: str, episodes: int, seed_start: int = DEFAULT_EVAL_SEED_START, weights=None,
                 policy: str = "idm", stride: int = 2, max_nodes: int = 16, radius: float = 50.0,
                 data_cache=None, allow_seen: bool = False, sensor: str = "none", intent: str = "signal",
                 signal=None) -> Dict:
    """ADE / FDE of stgat (`weights`, default the committed ones), cv and ctrv on `episodes` freshly
    simulated seeds from `seed_start` (or the synthetic scenario), plus the inference time.
    Seeds the weights' manifest lists as training / validation data are refused (SeenSeedsError)
    unless allow_seen. data_cache: a directory to reuse / store the simulated episodes.
    sensor: "none" = the ground-truth graph within `radius`; "front" / "surround" = what that
    sensor rig would see (history masked too). intent / signal: what the objects' turn_signal
    (eq. 1's p) carries, sim.make_env's intent ("signal" | "oracle" | "none") and signal
    parameters (training.recording.record_episode); cached episodes must match. Returns the JSON record."""
    from ..core.prediction import dataset as pdata
    from ..core.prediction.stgat import DEFAULT_WEIGHTS, STGATPredictor, load_weights
    from ..core.weights import read_manifest
    from ..training.recording import episode_intent, record_episode

    weights = Path(weights) if weights else None
    model = load_weights(weights)
    predictor = STGATPredictor(model)
    manifest = read_manifest(weights or DEFAULT_WEIGHTS)
    seen = set()
    for split in manifest.get("data", {}).get("seeds", {}).values():
        seen.update(split.get(scenario, []))
    seeds = list(range(seed_start, seed_start + episodes))
    overlap = sorted(seen.intersection(seeds))
    if overlap and not allow_seen:
        raise SeenSeedsError(f"seeds {overlap[:5]}... of {scenario} were used for training/validation; "
                             "pick fresh seeds (or --allow-seen)")
    recs = []
    for seed in seeds:
        if data_cache:
            p = Path(data_cache) / f"{scenario}_s{seed}.npz"
            if p.exists():
                rec = pdata.load_episode(p)
                if scenario != "synthetic" and (episode_intent(rec["meta"]) != intent or
                                                rec["meta"].get("signal") != _signal_meta(intent, signal)):
                    raise ValueError(f"{p} was recorded with intent {episode_intent(rec['meta'])!r} "
                                     f"{rec['meta'].get('signal') or ''}, not {intent!r} {signal or ''}: "
                                     "use another --data-cache")
                recs.append(rec)
                continue
        rec = (pdata.synthetic_episode(seed) if scenario == "synthetic"
               else record_episode(scenario, seed, policy=policy, intent=intent, signal=signal))
        if data_cache:
            pdata.save_episode(Path(data_cache) / f"{scenario}_s{seed}.npz", rec)
        recs.append(rec)
    rig = None
    if sensor != "none":
        from ..core.perception.sensor import make_sensor

        rig = make_sensor(sensor)
    S = pdata.concat_samples(pdata.build_samples(r, stride=stride, max_nodes=max_nodes, radius=radius,
                                                 need_future=False, sensor=rig) for r in recs)
    res = evaluate_predictors(S, predictor, T_f=model.cfg.T_f, dt=model.cfg.dt)
    res["inference"] = time_predictor(predictor, S)
    b = res["stgat"]
    res["vs_cv_fde_3s"] = 1.0 - b["fde_3s"] / res["cv"]["fde_3s"]
    res["vs_cv_ade_3s"] = 1.0 - b["ade_3s"] / res["cv"]["ade_3s"]
    res["vs_ctrv_fde_3s"] = 1.0 - b["fde_3s"] / res["ctrv"]["fde_3s"]
    res["vs_ctrv_ade_3s"] = 1.0 - b["ade_3s"] / res["ctrv"]["ade_3s"]
    res.update(scenario=scenario, seeds=seeds, policy=policy, weights=str(weights or "default"),
               weights_sha256=manifest.get("sha256"), stride=stride, radius_m=radius,
               max_nodes=max_nodes, sensor=sensor, intent=intent)
    if intent == "signal":
        res["signal"] = _signal_meta(intent, signal)
    return res


def _signal_meta(intent: str, signal) -> Optional[Dict]:
    """The signal parameters an episode of `intent` is recorded with (None unless "signal")."""
    if intent != "signal":
        return None
    from ..sim.signals import SignalParams

    return asdict(SignalParams.from_kwargs(**(signal or {})))


# ------------------------------------------------------------------------------------------------
# bench
def synthetic_frame(N: int, T_h: int = 10, seed: int = 0):
    """A plausible graph: N vehicles moving along arcs, all observed."""
    rng = np.random.default_rng(seed)
    feats = np.zeros((T_h, N, 10))
    x0 = rng.uniform(-40, 40, N); y0 = rng.uniform(-40, 40, N)
    yaw0 = rng.uniform(-np.pi, np.pi, N); v = rng.uniform(2, 12, N); w = rng.uniform(-0.3, 0.3, N)
    for k in range(T_h):
        tt = (k - T_h + 1) * 0.1
        yaw = yaw0 + w * tt
        feats[k, :, 0] = x0 + v * np.cos(yaw) * tt
        feats[k, :, 1] = y0 + v * np.sin(yaw) * tt
        feats[k, :, 2] = yaw
        feats[k, :, 3] = v * np.cos(yaw); feats[k, :, 4] = v * np.sin(yaw)
        feats[k, :, 7] = -w * np.sin(yaw); feats[k, :, 8] = w * np.cos(yaw)
    return feats, np.ones((T_h, N), bool)


class _ReferencePredictor:
    """The straightforward implementation the budget is quoted against: eager torch, torch.nn.GRU
    encoder and a 30-step torch.nn.GRU decoder (dec_chunk = 1), no op fusion."""

    def __init__(self, model):
        self.m = model.eval()

    def predict(self, feats, mask):
        import torch
        import torch.nn.functional as F

        from ..core.prediction.stgat import local_to_map, prepare

        P = prepare(feats[None], mask[None], self.m.cfg.T_f, self.m.cfg.dt)
        with torch.inference_mode():
            m = self.m
            x, pos, msk = (torch.from_numpy(a) for a in (P.x, P.pos, P.mask))
            B, T, N, _ = x.shape
            z = F.relu(m.embed(x * m.in_scale))
            z = z + F.elu(m.gat(z, pos, msk))
            _, h = m.enc(z.transpose(1, 2).reshape(B * N, T, -1))
            o, _ = m.dec(m.dec_in.unsqueeze(0).expand(B * N, -1, -1), h)
            res = m.head(o).view(B, N, m.cfg.T_f, 3).cumsum(2)
        local = res.numpy().astype(np.float64)
        local[..., :2] += P.cv
        return local_to_map(local, P.ref)[0], h[0, :1].numpy()


def bench_predictor(agents: Sequence[int] = (8, 16, 32, 64), reps: int = 300, weights=None) -> Dict[int, Dict[str, float]]:
    """Per agent count: ST-GAT ms/frame (median, mean, min, thread CPU) of `weights` (an untrained
    net if they do not load), the eager reference's, and constant velocity's, on one thread."""
    threads(1)
    from ..core.prediction.kinematic import predict_cv
    from ..core.prediction.stgat import STGAT, STGATConfig, STGATPredictor, load_weights

    try:
        predictor = STGATPredictor(load_weights(weights))
    except Exception:
        predictor = STGATPredictor(STGAT())
    # the straightforward reference, timed interleaved with the real one (same load on the
    # machine): same model size, eager torch, 30-step GRU decoder (dec_chunk = 1)
    ref_cfg = STGATConfig(**{**asdict(predictor.cfg), "dec_chunk": 1})
    reference = _ReferencePredictor(STGAT(ref_cfg))
    out = {}
    for N in agents:
        f, m = synthetic_frame(N)
        for _ in range(30):
            predictor.predict(f, m)
            reference.predict(f, m)
        ts, cpu, rs = [], [], []
        for _ in range(reps):
            t0, c0 = time.perf_counter(), time.thread_time()
            predictor.predict(f, m)
            ts.append(time.perf_counter() - t0)
            cpu.append(time.thread_time() - c0)
            t0 = time.perf_counter()
            reference.predict(f, m)
            rs.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        for _ in range(reps):
            predict_cv(f, m)
        cv = (time.perf_counter() - t0) / reps
        out[N] = {"stgat_ms": 1e3 * float(np.median(ts)), "stgat_mean_ms": 1e3 * float(np.mean(ts)),
                  "stgat_min_ms": 1e3 * float(np.min(ts)), "stgat_cpu_ms": 1e3 * float(np.median(cpu)),
                  "reference_ms": 1e3 * float(np.median(rs)), "reference_min_ms": 1e3 * float(np.min(rs)),
                  "cv_ms": 1e3 * cv}
    return out
