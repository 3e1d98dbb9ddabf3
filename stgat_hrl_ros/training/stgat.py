"""ST-GAT training (behind `stgat-hrl train-predictor`): batches of the collected samples
(core.prediction.dataset) with field-of-view augmentation, the masked displacement + yaw loss,
validation ADE / FDE, early stopping and a resumable checkpoint.

Outputs of `train_predictor(..., out=OUT.pt)`: OUT.pt (weights, core.weights format) with its
manifest OUT.json (sha256, config, data seeds, metrics, history), OUT.csv (loss log), OUT.png (loss
curve) and OUT.ckpt (training checkpoint: model + optimiser + early-stopping state, for resume).
"""
from __future__ import annotations

import csv
import math
import time
from dataclasses import asdict
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np


def batch_tensors(S: Dict, idx: np.ndarray, cfg, rng: Optional[np.random.Generator] = None):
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


def loss_terms(model, batch, yaw_weight: float = 0.5):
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
            b = batch_tensors(S, idx, cfg)
            _, l2, fde = loss_terms(model, b)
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

    from ..core.prediction.stgat import STGAT, STGATConfig, save_weights
    from ..core.weights import read_weights, write_manifest, write_weights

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
        ck = read_weights(ckpt_path, "stgat-checkpoint", check_manifest=False, what="ST-GAT training checkpoint")
        if ck.config == asdict(cfg):
            model.load_state_dict(ck.state["model"])
            opt.load_state_dict(ck.state["opt"])
            start_epoch, best, bad = int(ck.meta["epoch"]), float(ck.meta["best"]), int(ck.meta["bad"])
            best_state = ck.state.get("best_state")
            history = list(ck.meta["history"])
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
            b = batch_tensors(train, idx, cfg, rng if augment else None)
            loss, l2, _ = loss_terms(model, b)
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
        write_weights(ckpt_path, "stgat-checkpoint",
                      {"model": model.state_dict(), "opt": opt.state_dict(),
                       **({} if best_state is None else {"best_state": best_state})},
                      asdict(cfg), {"epoch": epoch + 1, "best": best, "bad": bad, "history": history})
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
    manifest = write_manifest(
        out, sha, "stgat", config=asdict(cfg), latent_dim=cfg.latent_dim, data=data_info or {},
        train_samples=int(n), val_samples=int(len(val["feats"])),
        metrics={"val_ade_3s": v_ade, "val_fde_3s": v_fde, "epochs_run": len(history),
                 "val_init_ade_3s": init_ade, "val_init_fde_3s": init_fde,
                 "stopped": stopped, "minutes": (time.time() - t0) / 60.0},
        training={"batch": batch, "lr": lr, "seed": seed, "torch_threads": torch.get_num_threads(),
                  "augment": augment, "epochs": epochs, "max_minutes": max_minutes,
                  "init": str(init) if init else None},
        history=history)
    plot_history(history, out.with_suffix(".png"))
    return manifest


def plot_history(history: List[Dict], path) -> None:
    """Train / val ADE and val FDE per epoch as PNG (nothing without matplotlib or history)."""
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


def dataset_info(data_dir) -> Dict:
    """{dir, seeds: {split: {scenario: [seed, ...]}}} of a collected data set (the manifest's `data`)."""
    from ..core.prediction import dataset as pdata

    info = {"dir": str(data_dir), "seeds": {}}
    for split in pdata.SPLITS:
        by_scen: Dict[str, List[int]] = {}
        for p in pdata.episode_paths(data_dir, split):
            scen, _, seed = p.stem.rpartition("_s")
            by_scen.setdefault(scen, []).append(int(seed))
        info["seeds"][split] = {k: sorted(v) for k, v in by_scen.items()}
    return info
