"""What a trained WCSAC controller's safety critic predicts against what happens (eq. 10's
constraint, checked from the shipped file): the deterministic actor drives the controller's own
training environment (training.envs.ControllerEnv with the manifest's configuration, rule-planner
plans, unperturbed) on validation seeds; at every frame the critic's min_j Q_safe,j(s, a) (the
predicted discounted cost-to-go) is set beside the realised one, G_t = sum_k gamma^k c_{t+k} with
the training cost c = RiskAssessment.risk in [0, 1] per 0.1 s frame (1 on collision) and the
training gamma, and the hinge of eq. 10 is active where min_j Q_safe,j > d. d and Q_safe are in
those units: a discounted sum of per-frame risk (gamma 0.98: about 5 s of look-ahead; d = 0.5 is
half a second of certain collision risk, discounted)."""
from __future__ import annotations

import csv
from pathlib import Path
from typing import Dict, Optional, Sequence

import numpy as np

from ..config import SCENARIOS, VALIDATION_SEED_START


def discounted_to_go(costs: Sequence[float], gamma: float) -> np.ndarray:
    """G_t = c_t + gamma G_{t+1}, G_T = 0 after the last frame (the episode ended)."""
    g, out = 0.0, np.zeros(len(costs))
    for t in range(len(costs) - 1, -1, -1):
        g = float(costs[t]) + gamma * g
        out[t] = g
    return out


def training_hinge_activity(run_dir) -> Optional[Dict]:
    """Mean and last-quarter mean of updates.csv's hinge_active (share of each logged batch with
    min_j Q_safe,j(s, pi(s)) > d) over the RL phase of a run; None when the log lacks the column."""
    path = Path(run_dir) / "updates.csv"
    if not path.is_file():
        return None
    with open(path) as fh:
        vals = [float(r["hinge_active"]) for r in csv.DictReader(fh) if r.get("hinge_active") not in (None, "")]
    if not vals:
        return None
    q = vals[-max(1, len(vals) // 4):]
    return {"logged_updates": len(vals), "mean": float(np.mean(vals)), "last_quarter_mean": float(np.mean(q))}


def critic_check(weights, episodes: int = 20, seed_start: int = VALIDATION_SEED_START,
                 scenarios: Sequence[str] = SCENARIOS, run_dir=None) -> Dict:
    """Predicted against realised safety cost of controller `weights` (with its critics) on
    `episodes` validation seeds per scenario; see the module docstring."""
    from ..core.weights import CriticNet, PolicyNet, WeightsError, read_manifest
    from .loop import make_stage_env

    weights = Path(weights)
    man = read_manifest(weights)
    if man.get("stage") != "controller":
        raise WeightsError(f"{weights}: not a controller (stage {man.get('stage')!r})")
    cfg = dict(man["config"])
    actor, critic = PolicyNet(weights, expect={"stage": "controller"}), CriticNet(weights)
    gamma, d = float(cfg["sac"]["gamma"]), float(cfg["wcsac"]["d"])
    env = make_stage_env("controller", cfg, tuple(scenarios))
    pred, real, outcomes = [], [], {}
    per_episode = []
    try:
        for scen in scenarios:
            for seed in range(seed_start, seed_start + episodes):
                obs, info = env.reset(seed=seed, options={"scenario": scen, "perturb": False})
                q, c = [], []
                while True:
                    a = actor(obs)
                    q.append(float(critic.q(obs, a)[2:].min()))
                    obs, _, te, tr, info = env.step(a)
                    c.append(float(info["cost"]))
                    if te or tr:
                        break
                g = discounted_to_go(c, gamma)
                pred.extend(q)
                real.extend(g.tolist())
                outcomes[info["outcome"]] = outcomes.get(info["outcome"], 0) + 1
                per_episode.append({"scenario": scen, "seed": seed, "outcome": info["outcome"], "frames": len(c),
                                    "cost": float(np.sum(c)), "max_pred": float(np.max(q)),
                                    "hinge_active": float(np.mean(np.asarray(q) > d))})
    finally:
        env.close()
    p, r = np.asarray(pred), np.asarray(real)
    edges = np.quantile(p, np.linspace(0, 1, 11))
    bins = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (p >= lo) & (p <= hi)
        if m.any():
            bins.append({"pred_lo": float(lo), "pred_hi": float(hi), "frames": int(m.sum()),
                         "mean_pred": float(p[m].mean()), "mean_real": float(r[m].mean())})
    return {"weights": str(weights), "sha256": actor.sha256, "state": man.get("state", "map"),
            "units": "discounted sum of per-frame risk in [0, 1] (frame 0.1 s), gamma from the training config",
            "gamma": gamma, "d": d, "episodes_per_scenario": episodes, "seed_start": seed_start,
            "scenarios": list(scenarios), "frames": int(len(p)), "outcomes": outcomes,
            "mean_pred": float(p.mean()), "mean_real": float(r.mean()),
            "corr": float(np.corrcoef(p, r)[0, 1]) if p.std() > 0 and r.std() > 0 else None,
            "hinge_active_eval": float(np.mean(p > d)), "realised_above_d": float(np.mean(r > d)),
            "calibration": bins, "training_hinge": training_hinge_activity(run_dir) if run_dir else None,
            "episodes_detail": per_episode}
