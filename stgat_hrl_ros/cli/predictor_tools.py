"""`stgat-hrl collect | train-predictor | predict-eval` and `stgat-hrl bench predictor`.

collect          run seeded sim episodes (traffic + a baseline ego driver), write one npz per
                 episode under DIR/{train,val,test}/ (format: core/prediction_data.py)
train-predictor  train the ST-GAT on DIR/train (early stopping on DIR/val), write weights
                 (.pt), manifest (.json: sha256, config, data seeds, metrics), loss log (.csv),
                 loss curve (.png) and a resumable checkpoint (.ckpt)
predict-eval     ADE / FDE at 1, 2, 3 s for stgat, cv and ctrv on freshly simulated seeds that the
                 model never saw, plus the ST-GAT inference time per frame
bench predictor  ST-GAT ms/frame for 8/16/32/64 agents on one CPU thread, vs the cv baseline
"""
from __future__ import annotations

import csv
import json
import math
import os
import time
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np

HORIZONS_S = (1.0, 2.0, 3.0)
DEFAULT_EVAL_SEED_START = 100000


def _threads(n: int = 1) -> None:
    import torch

    torch.set_num_threads(n)
    os.environ.setdefault("OMP_NUM_THREADS", str(n))


# ------------------------------------------------------------------------------------------------
# collect
def cmd_collect(args) -> int:
    from ..core.prediction import dataset as pdata
    from ..training.recording import record_episode

    out = Path(args.out)
    seeds = range(args.seed_start, args.seed_start + args.episodes)
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        tqdm = lambda x, **k: x  # noqa: E731
    n_frames = 0
    for seed in tqdm(seeds, desc=f"collect {args.scenario}", unit="ep"):
        path = out / pdata.split_of(seed) / f"{args.scenario}_s{seed}.npz"
        if path.exists() and not args.overwrite:
            continue
        if args.scenario == "synthetic":
            rec = pdata.synthetic_episode(seed)
        else:
            rec = record_episode(args.scenario, seed, policy=args.policy, max_steps=args.max_steps)
        pdata.save_episode(path, rec)
        n_frames += len(rec["t"])
    print(f"collect: {args.episodes} episodes of {args.scenario} ({n_frames} new frames) -> {out}")
    return 0


# ------------------------------------------------------------------------------------------------
# training
def _batch_tensors(S: Dict, idx: np.ndarray, cfg, rng: Optional[np.random.Generator] = None):
    """Sample rows idx -> torch tensors (x, pos, mask, cv, tgt_local, loss_mask), trimmed to the
    batch's largest node count. With `rng` (training) the histories are augmented the way a
    limited field of view shortens them: each neighbour loses its first k frames with p = 0.25
    (it 'just appeared') and is dropped entirely with p = 0.1."""
    import torch

    from ..core.prediction.stgat import map_to_local, prepare

    mask = S["mask"][idx]
    n_used = int(np.max(np.flatnonzero(mask.any(axis=(0, 1))), initial=0)) + 1
    mask = mask[:, :, :n_used].copy()
    if rng is not None:
        B, T, N = mask.shape
        k = np.where(rng.random((B, N)) < 0.25, rng.integers(1, T, (B, N)), 0)
        k[:, 0] = 0
        mask &= np.arange(T)[None, :, None] >= k[:, None, :]
        drop = rng.random((B, N)) < 0.1
        drop[:, 0] = False
        mask &= ~drop[:, None, :]
    feats = S["feats"][idx][:, :, :n_used]
    P = prepare(feats, mask, cfg.T_f, cfg.dt)
    fut = S["fut"][idx][:, :n_used].astype(np.float64)
    tgt = map_to_local(fut, P.ref).astype(np.float32)
    lm = S["fut_mask"][idx][:, :n_used] & mask[:, -1, :, None]
    lm[:, 0] = False  # the ego's own future is not a prediction target
    t = torch.from_numpy
    return t(P.x), t(P.pos), t(P.mask), t(P.cv), t(tgt), t(lm)


def _loss(model, batch, yaw_weight: float = 0.5):
    import torch

    x, pos, mask, cv, tgt, lm = batch
    res, _ = model(x, pos, mask)
    pred_xy = cv + res[..., :2]
    err = torch.sqrt(((pred_xy - tgt[..., :2]) ** 2).sum(-1) + 1e-6)           # (B, N, T_f)
    dyaw = torch.atan2(torch.sin(res[..., 2] - tgt[..., 2]), torch.cos(res[..., 2] - tgt[..., 2]))
    w = lm.float()
    n = w.sum().clamp_min(1.0)
    l2 = (err * w).sum() / n
    ly = (dyaw.abs() * w).sum() / n
    fde = (err[..., -1] * w[..., -1]).sum() / w[..., -1].sum().clamp_min(1.0)
    return l2 + yaw_weight * ly, l2, fde


def evaluate_samples(model, S: Dict, cfg, batch: int = 256):
    """Masked ADE/FDE (3 s) over samples S (no grad)."""
    import torch

    n_tot = err_tot = fde_tot = n_f = 0.0
    model.eval()
    with torch.no_grad():
        for i in range(0, len(S["feats"]), batch):
            idx = np.arange(i, min(i + batch, len(S["feats"])))
            b = _batch_tensors(S, idx, cfg)
            _, l2, fde = _loss(model, b)
            w = b[5].float()
            n_tot += float(w.sum())
            err_tot += float(l2) * float(w.sum())
            nf = float(w[..., -1].sum())
            fde_tot += float(fde) * nf
            n_f += nf
    model.train()
    return err_tot / max(n_tot, 1.0), fde_tot / max(n_f, 1.0)


def train_predictor(train: Dict, val: Dict, out, cfg=None, epochs: int = 30, max_minutes: float = 60.0,
                    batch: int = 64, lr: float = 2e-3, patience: int = 5, seed: int = 0,
                    data_info: Optional[Dict] = None, resume: bool = True, progress: bool = True,
                    steps_per_epoch: Optional[int] = None, augment: bool = True, init=None) -> Dict:
    """Train on sample dicts; writes OUT.pt/.json/.csv/.png/.ckpt. Returns the manifest dict."""
    import torch

    from ..core.files import atomic_write_json
    from ..core.prediction.stgat import STGAT, STGATConfig, save_weights

    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        tqdm = None
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    ckpt_path = out.with_suffix(".ckpt")
    csv_path = out.with_suffix(".csv")
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    cfg = cfg or STGATConfig()
    model = STGAT(cfg)
    if init is not None:   # fine-tuning: start from existing weights (their config wins)
        from ..core.prediction.stgat import load_weights

        model = load_weights(init)
        cfg = model.cfg
        model.train()
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    start_epoch, best, bad, history = 0, math.inf, 0, []
    best_state = None
    if resume and ckpt_path.exists():
        ck = torch.load(ckpt_path, map_location="cpu", weights_only=True)
        if ck.get("config") == __import__("dataclasses").asdict(cfg):
            model.load_state_dict(ck["model"])
            opt.load_state_dict(ck["opt"])
            start_epoch, best, bad = int(ck["epoch"]), float(ck["best"]), int(ck["bad"])
            best_state = ck["best_state"]
            history = json.loads(ck["history"])
            rng = np.random.default_rng(seed + start_epoch)
            print(f"resumed from {ckpt_path} at epoch {start_epoch} (best val ADE {best:.3f})")
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(epochs, 1), eta_min=lr * 0.05,
                                                       last_epoch=start_epoch - 1 if start_epoch else -1)
    init_ade, init_fde = evaluate_samples(model, val, cfg) if start_epoch == 0 else (None, None)
    if init_ade is not None:
        print(f"val at init (= constant velocity, the head starts at zero): ADE {init_ade:.3f} m, "
              f"FDE {init_fde:.3f} m", flush=True)
    t0 = time.time()
    n = len(train["feats"])
    per_epoch = n // batch if steps_per_epoch is None else steps_per_epoch
    stopped = "epochs"
    for epoch in range(start_epoch, epochs):
        model.train()
        perm = rng.permutation(n)
        it = range(per_epoch)
        bar = tqdm(it, desc=f"epoch {epoch + 1}/{epochs}", unit="batch", leave=False, mininterval=5.0) if (tqdm and progress) else it
        tl, tn = 0.0, 0
        timed_out = False
        for k in bar:
            idx = perm[(k * batch) % n: (k * batch) % n + batch]
            if len(idx) == 0:
                continue
            b = _batch_tensors(train, idx, cfg, rng if augment else None)
            loss, l2, _ = _loss(model, b)
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
            opt.step()
            tl += float(l2.detach()); tn += 1
            if tqdm and progress and k % 50 == 0:
                bar.set_postfix(ade=f"{tl / tn:.3f}", refresh=False)
            if (time.time() - t0) / 60.0 > max_minutes:
                timed_out = True
                break
        sched.step()
        v_ade, v_fde = evaluate_samples(model, val, cfg)
        row = dict(epoch=epoch + 1, train_ade=tl / max(tn, 1), val_ade=v_ade, val_fde=v_fde,
                   lr=opt.param_groups[0]["lr"], minutes=(time.time() - t0) / 60.0)
        history.append(row)
        print(f"epoch {epoch + 1}: train ADE {row['train_ade']:.3f} m, val ADE {v_ade:.3f} m, "
              f"val FDE {v_fde:.3f} m ({row['minutes']:.1f} min)", flush=True)
        if v_ade < best - 1e-4:
            best, bad = v_ade, 0
            best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
            save_weights(model, out)  # the best so far is always on disk
        else:
            bad += 1
        with open(csv_path, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(history[0]))
            w.writeheader()
            w.writerows(history)
        torch.save({"config": __import__("dataclasses").asdict(cfg), "model": model.state_dict(),
                    "opt": opt.state_dict(), "epoch": epoch + 1, "best": best, "bad": bad,
                    "best_state": best_state, "history": json.dumps(history)}, ckpt_path)
        if bad >= patience:
            stopped = "early-stop"
            break
        if timed_out:
            stopped = "max-minutes"
            break
    if best_state is None:
        best_state = model.state_dict()
    model.load_state_dict(best_state)
    sha = save_weights(model, out)
    v_ade, v_fde = evaluate_samples(model, val, cfg)
    manifest = {
        "file": out.name, "sha256": sha, "format": "stgat_hrl_ros.stgat/1",
        "config": __import__("dataclasses").asdict(cfg), "latent_dim": cfg.latent_dim,
        "data": data_info or {}, "train_samples": int(n), "val_samples": int(len(val["feats"])),
        "metrics": {"val_ade_3s": v_ade, "val_fde_3s": v_fde, "epochs_run": len(history),
                    "val_init_ade_3s": init_ade, "val_init_fde_3s": init_fde,
                    "stopped": stopped, "minutes": (time.time() - t0) / 60.0},
        "training": {"batch": batch, "lr": lr, "seed": seed, "torch_threads": torch.get_num_threads(),
                     "augment": augment, "epochs": epochs, "max_minutes": max_minutes,
                     "init": str(init) if init else None},
        "history": history,
    }
    atomic_write_json(out.with_suffix(".json"), manifest)
    _plot(history, out.with_suffix(".png"))
    return manifest


def _plot(history: List[Dict], path) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:  # pragma: no cover
        return
    if not history:
        return
    ep = [h["epoch"] for h in history]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(ep, [h["train_ade"] for h in history], label="train ADE (3 s)")
    ax.plot(ep, [h["val_ade"] for h in history], label="val ADE (3 s)")
    ax.plot(ep, [h["val_fde"] for h in history], label="val FDE (3 s)")
    ax.set_xlabel("epoch")
    ax.set_ylabel("m")
    ax.set_title("ST-GAT training")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _data_info(data_dir) -> Dict:
    from ..core.prediction import dataset as pdata

    info = {"dir": str(data_dir), "seeds": {}}
    for split in pdata.SPLITS:
        by_scen: Dict[str, List[int]] = {}
        for p in pdata.episode_paths(data_dir, split):
            scen, _, seed = p.stem.rpartition("_s")
            by_scen.setdefault(scen, []).append(int(seed))
        info["seeds"][split] = {k: sorted(v) for k, v in by_scen.items()}
    return info


def cmd_train(args) -> int:
    _threads(1)
    from ..core.prediction import dataset as pdata
    from ..core.prediction.stgat import STGATConfig

    kw = dict(stride=args.stride, max_nodes=args.max_nodes, radius=args.radius)
    train = pdata.load_split(args.data, "train", **kw)
    val = pdata.load_split(args.data, "val", **{**kw, "stride": max(args.stride, 2)})
    print(f"train samples {len(train['feats'])}, val samples {len(val['feats'])}")
    cfg = STGATConfig(d_model=args.d_model, heads=args.heads, latent_dim=args.latent_dim, dec_chunk=args.dec_chunk)
    m = train_predictor(train, val, args.out, cfg=cfg, epochs=args.epochs, max_minutes=args.max_minutes,
                        batch=args.batch, lr=args.lr, patience=args.patience, seed=args.seed,
                        data_info=_data_info(args.data), resume=not args.no_resume,
                        steps_per_epoch=args.steps_per_epoch, init=args.init)
    print(json.dumps(m["metrics"], indent=2))
    return 0


# ------------------------------------------------------------------------------------------------
# evaluation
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


def cmd_predict_eval(args) -> int:
    from ..training.recording import record_episode
    _threads(1)
    from ..core.files import atomic_write_json
    from ..core.prediction import dataset as pdata
    from ..core.prediction.stgat import STGATPredictor, load_weights

    weights = Path(args.weights) if args.weights else None
    model = load_weights(weights)
    predictor = STGATPredictor(model)
    manifest_path = (weights or __import__("stgat_hrl_ros.core.stgat", fromlist=["x"]).DEFAULT_WEIGHTS).with_suffix(".json")
    manifest = json.loads(manifest_path.read_text())
    seen = set()
    for split in manifest.get("data", {}).get("seeds", {}).values():
        seen.update(split.get(args.scenario, []))
    seeds = list(range(args.seed_start, args.seed_start + args.episodes))
    overlap = sorted(seen.intersection(seeds))
    if overlap and not args.allow_seen:
        raise SystemExit(f"predict-eval: seeds {overlap[:5]}... of {args.scenario} were used for training/"
                         "validation; pick fresh seeds (or --allow-seen)")
    recs = []
    for seed in seeds:
        if args.data_cache:
            p = Path(args.data_cache) / f"{args.scenario}_s{seed}.npz"
            if p.exists():
                recs.append(pdata.load_episode(p))
                continue
        rec = (pdata.synthetic_episode(seed) if args.scenario == "synthetic"
               else record_episode(args.scenario, seed, policy=args.policy))
        if args.data_cache:
            pdata.save_episode(Path(args.data_cache) / f"{args.scenario}_s{seed}.npz", rec)
        recs.append(rec)
    sensor = None
    if args.sensor != "none":
        from ..core.perception.sensor import make_sensor

        sensor = make_sensor(args.sensor)
    S = pdata.concat_samples(pdata.build_samples(r, stride=args.stride, max_nodes=args.max_nodes,
                                                 radius=args.radius, need_future=False, sensor=sensor)
                             for r in recs)
    res = evaluate_predictors(S, predictor, T_f=model.cfg.T_f, dt=model.cfg.dt)
    res["inference"] = time_predictor(predictor, S)
    b = res["stgat"]
    res["vs_cv_fde_3s"] = 1.0 - b["fde_3s"] / res["cv"]["fde_3s"]
    res["vs_cv_ade_3s"] = 1.0 - b["ade_3s"] / res["cv"]["ade_3s"]
    res["vs_ctrv_fde_3s"] = 1.0 - b["fde_3s"] / res["ctrv"]["fde_3s"]
    res["vs_ctrv_ade_3s"] = 1.0 - b["ade_3s"] / res["ctrv"]["ade_3s"]
    res.update(scenario=args.scenario, seeds=seeds, policy=args.policy, weights=str(weights or "default"),
               weights_sha256=manifest.get("sha256"), stride=args.stride, radius_m=args.radius,
               max_nodes=args.max_nodes, sensor=args.sensor)
    atomic_write_json(args.json, res)
    print(f"{'':6s} " + " ".join(f"{k:>8s}" for k in res["cv"]))
    for name in ("stgat", "cv", "ctrv"):
        print(f"{name:6s} " + " ".join(f"{v:8.3f}" for v in res[name].values()))
    print(f"ST-GAT vs cv at 3 s: ADE -{100 * res['vs_cv_ade_3s']:.1f} %, FDE -{100 * res['vs_cv_fde_3s']:.1f} %; "
          f"inference {res['inference']['mean_ms']:.3f} ms/frame ({res['inference']['mean_agents']:.1f} agents)")
    return 0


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


def bench_predictor(agents=(8, 16, 32, 64), reps: int = 300, weights=None) -> Dict[int, Dict[str, float]]:
    _threads(1)
    from ..core.prediction.kinematic import predict_cv
    from ..core.prediction.stgat import STGAT, STGATConfig, STGATPredictor, load_weights

    try:
        predictor = STGATPredictor(load_weights(weights))
    except Exception:
        predictor = STGATPredictor(STGAT())
    # the straightforward reference, timed interleaved with the real one (same load on the
    # machine): same model size, eager torch, 30-step GRU decoder (dec_chunk = 1)
    ref_cfg = STGATConfig(**{**__import__("dataclasses").asdict(predictor.cfg), "dec_chunk": 1})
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


def cmd_bench(args) -> int:
    res = bench_predictor(tuple(args.agents), args.reps, args.weights)
    print("ST-GAT inference per frame (prepare + net + map-frame output), one CPU thread, T_h = 10, "
          "T_f = 30, median of %d frames; reference = eager torch with a 30-step GRU decoder, timed "
          "interleaved; load average %.1f" % (args.reps, os.getloadavg()[0]))
    print("(on a shared, loaded machine the median includes preemption; min is the uncontended cost)")
    print(f"{'agents':>6s} {'stgat ms':>9s} {'min ms':>7s} {'cpu ms':>7s} {'ref ms':>7s} {'ref min':>7s} "
          f"{'ref/stgat (min)':>15s} {'cv ms':>7s}")
    for N, r in res.items():
        print(f"{N:6d} {r['stgat_ms']:9.3f} {r['stgat_min_ms']:7.3f} {r['stgat_cpu_ms']:7.3f} "
              f"{r['reference_ms']:7.3f} {r['reference_min_ms']:7.3f} "
              f"{r['reference_min_ms'] / r['stgat_min_ms']:15.2f} {r['cv_ms']:7.3f}")
    if args.json:
        from ..core.files import atomic_write_json

        atomic_write_json(args.json, {str(k): v for k, v in res.items()})
    return 0


# ------------------------------------------------------------------------------------------------
def register(sub) -> None:
    p = sub.add_parser("collect", help="record sim episodes for trajectory prediction (npz)")
    p.add_argument("--scenario", required=True, help="roundabout | fiveway | synthetic")
    p.add_argument("--episodes", type=int, required=True)
    p.add_argument("--seed-start", type=int, default=0)
    p.add_argument("--out", required=True)
    p.add_argument("--policy", default="idm")
    p.add_argument("--max-steps", type=int, default=None)
    p.add_argument("--overwrite", action="store_true")
    p.set_defaults(func=cmd_collect)

    p = sub.add_parser("train-predictor", help="train the ST-GAT on collected episodes")
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True, help="weights path (.pt); .json/.csv/.png/.ckpt beside it")
    p.add_argument("--epochs", type=int, default=30)
    p.add_argument("--max-minutes", type=float, default=60.0)
    p.add_argument("--batch", type=int, default=64)
    p.add_argument("--lr", type=float, default=2e-3)
    p.add_argument("--patience", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--stride", type=int, default=1, help="frames between training samples")
    p.add_argument("--max-nodes", type=int, default=16)
    p.add_argument("--radius", type=float, default=50.0)
    p.add_argument("--steps-per-epoch", type=int, default=None)
    p.add_argument("--d-model", type=int, default=32)
    p.add_argument("--heads", type=int, default=2)
    p.add_argument("--latent-dim", type=int, default=32)
    p.add_argument("--dec-chunk", type=int, default=10)
    p.add_argument("--no-resume", action="store_true")
    p.add_argument("--init", default=None, help="start from these weights (fine-tuning)")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("predict-eval", help="ADE/FDE of stgat, cv, ctrv on held-out seeds")
    p.add_argument("--scenario", required=True)
    p.add_argument("--episodes", type=int, required=True)
    p.add_argument("--seed-start", type=int, default=DEFAULT_EVAL_SEED_START)
    p.add_argument("--json", required=True)
    p.add_argument("--weights", default=None)
    p.add_argument("--policy", default="idm")
    p.add_argument("--stride", type=int, default=2)
    p.add_argument("--max-nodes", type=int, default=16)
    p.add_argument("--radius", type=float, default=50.0)
    p.add_argument("--data-cache", default=None, help="dir to cache/reuse the simulated episodes")
    p.add_argument("--allow-seen", action="store_true")
    p.add_argument("--sensor", default="none", choices=["none", "front", "surround"],
                   help="none: ground-truth graph of all vehicles within --radius (default); "
                        "front/surround: the graph a core/sensor.py rig would see (history masked too)")
    p.set_defaults(func=cmd_predict_eval)


def register_bench(bench_sub) -> None:
    p = bench_sub.add_parser("predictor", help="ST-GAT ms/frame for 8/16/32/64 agents (one thread)")
    p.add_argument("--agents", type=int, nargs="+", default=[8, 16, 32, 64])
    p.add_argument("--reps", type=int, default=300)
    p.add_argument("--weights", default=None)
    p.add_argument("--json", default=None)
    p.set_defaults(func=cmd_bench)
