"""The collision-risk module (core/risk.py) measured as a detector (behind `stgat-hrl risk-eval`).

Protocol (one row per predictor):
1. Drive seeded episodes with a baseline ego driver (default `idm`) and log every frame.
2. At every frame t compute `assess_risk` with
   - ego path: the ego's *realised* future poses t+dt..t+T_f*dt (the baseline driver has no
     explicit plan; its own future motion is what a plan would be);
   - neighbours: `cv` / `ctrv` (/ `stgat`) predictions from the perception stage's graph, i.e.
     through the sensor rig, exactly as the stack sees them; or `oracle`: the ground-truth futures
     of every vehicle (perfect perception and prediction: the geometry's upper bound).
   The detector score is the risk restricted to the next W = 2 s: max(per_step_cost[:W/dt]).
3. Label: frame t is positive when a collision or a near miss (ego-to-vehicle box distance below
   --near-miss-m, exact oriented-box distance) happens at a frame in (t, t+W].
4. Precision / recall at --threshold, a threshold sweep (PR curve, average precision), and the
   share of collisions warned within W before impact (with the warning lead time).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence

import numpy as np

from ..scaleout import local_pool, one_thread
from ..core.risk import RiskParams, assess_risk, obb_distance
from ..core.types import EGO, OBJ, Observation

DT = 0.1
T_F = 30                    # [frames] risk horizon (3 s), as in the stack
PREDICTORS = ("cv", "ctrv", "stgat", "oracle")
# Chosen on calibration seeds 200000-200059 (60 episodes per scenario, best pooled F1): any predicted
# overlap within the window scores >= ~0.005 (1/d with d <= ~100 m), and F1 was flat from 0 to 0.01 and
# fell above 0.02 -- the binary "overlap within 2 s" is the signal, 1/d is the severity weighting.
DEFAULT_THRESHOLD = 0.01
DEFAULT_MARGIN_M = 1.0      # ego-box margin matching the 1 m near-miss definition of the labels


# ----------------------------------------------------------------------------- pure helpers
def future_event_labels(events: np.ndarray, window: int) -> np.ndarray:
    """(K,) bool: label[k] = any(events[k+1 : k+1+window]) (an event strictly after k, within window)."""
    ev = np.asarray(events, dtype=bool)
    if ev.ndim != 1:
        raise ValueError(f"events must be 1-D, got shape {ev.shape}")
    if window < 1:
        raise ValueError(f"window must be >= 1 frame, got {window}")
    c = np.concatenate([[0], np.cumsum(ev)])
    k = np.arange(ev.size)
    hi = np.minimum(k + 1 + window, ev.size)
    return (c[hi] - c[np.minimum(k + 1, ev.size)]) > 0


def detection_counts(scores: np.ndarray, labels: np.ndarray, threshold: float) -> Dict[str, float]:
    """Confusion counts and precision/recall/F1 of `score >= threshold and score > 0`.

    precision is NaN when nothing fires, recall NaN when there are no positives."""
    s = np.asarray(scores, dtype=np.float64)
    y = np.asarray(labels, dtype=bool)
    if s.shape != y.shape:
        raise ValueError(f"scores {s.shape} and labels {y.shape} differ in shape")
    fire = (s > 0) & (s >= threshold)
    tp = int(np.sum(fire & y)); fp = int(np.sum(fire & ~y)); fn = int(np.sum(~fire & y)); tn = int(np.sum(~fire & ~y))
    prec = tp / (tp + fp) if tp + fp else float("nan")
    rec = tp / (tp + fn) if tp + fn else float("nan")
    f1 = 2 * prec * rec / (prec + rec) if (tp and np.isfinite(prec) and np.isfinite(rec)) else 0.0
    return {"threshold": float(threshold), "tp": tp, "fp": fp, "fn": fn, "tn": tn,
            "precision": prec, "recall": rec, "f1": f1}


def average_precision(scores: np.ndarray, labels: np.ndarray) -> float:
    """Area under the step PR curve (sklearn's definition); frames with score 0 never fire."""
    s = np.asarray(scores, dtype=np.float64)
    y = np.asarray(labels, dtype=bool)
    n_pos = int(y.sum())
    if n_pos == 0:
        return float("nan")
    fire = s > 0
    order = np.argsort(-s[fire], kind="stable")
    ys, ss = y[fire][order], s[fire][order]
    tp = np.cumsum(ys)
    fp = np.cumsum(~ys)
    last = np.r_[np.diff(ss) != 0, True]        # one PR point per distinct threshold
    prec, rec = tp[last] / (tp[last] + fp[last]), tp[last] / n_pos
    return float(np.sum(np.diff(np.r_[0.0, rec]) * prec))


def sweep_thresholds() -> np.ndarray:
    """Thresholds for the sweep: 0 (any overlap) plus a log grid from 1e-3 to 1."""
    return np.concatenate([[0.0], np.logspace(-3, 0, 31)])


# ----------------------------------------------------------------------------- episode logging
@dataclass
class EpisodeLog:
    seed: int
    outcome: str
    t: np.ndarray            # (K,) [s]
    ego: np.ndarray          # (K, len(EGO_FIELDS))
    objects: List[np.ndarray]  # K arrays (N_k, len(OBJ_FIELDS)), all vehicles, ground truth


def run_logged_episode(scenario: str, policy: str, seed: int, vehicles: Optional[int], sensor: str) -> EpisodeLog:
    """Drive one seeded episode with the registry's `policy` and keep every frame's ground truth."""
    from ..drivers.registry import make_driver
    from ..sim import make_env

    env = make_env(scenario, vehicles=vehicles)
    driver = make_driver(policy, scenario=scenario, sensor=sensor)
    obs, info = env.reset(seed=seed)
    driver.reset(info["route"], seed)
    ts, egos, objs = [obs.t], [obs.ego.copy()], [obs.objects.copy()]
    while True:
        obs, _, terminated, truncated, info = env.step(driver.act(obs))
        ts.append(obs.t); egos.append(obs.ego.copy()); objs.append(obs.objects.copy())
        if terminated or truncated:
            break
    env.close()
    return EpisodeLog(seed, str(info["outcome"]), np.asarray(ts), np.stack(egos), objs)


def near_miss_events(log: EpisodeLog, near_miss_m: float) -> np.ndarray:
    """(K,) bool: box distance ego <-> any vehicle < near_miss_m, or the collision frame."""
    ev = np.zeros(len(log.t), dtype=bool)
    ego_box = log.ego[:, [EGO["x"], EGO["y"], EGO["yaw"], EGO["length"], EGO["width"]]]
    for k, o in enumerate(log.objects):
        if len(o):
            b = o[:, [OBJ["x"], OBJ["y"], OBJ["yaw"], OBJ["length"], OBJ["width"]]]
            ev[k] = bool(np.min(obb_distance(ego_box[k][None], b)) < near_miss_m)
    if log.outcome == "collision":
        ev[-1] = True
    return ev


def _ego_future(log: EpisodeLog, k: int, T: int) -> np.ndarray:
    """(T, 3) ego poses at frames k+1..k+T; past the end of the log the last pose is held."""
    idx = np.minimum(np.arange(k + 1, k + 1 + T), len(log.t) - 1)
    return log.ego[idx][:, [EGO["x"], EGO["y"], EGO["yaw"]]]


def _oracle_table(log: EpisodeLog):
    """ids (M,), poses (K, M, 3) NaN where absent, sizes (M, 2)."""
    ids = np.unique(np.concatenate([o[:, OBJ["id"]] for o in log.objects if len(o)] or [np.zeros(0)])).astype(np.int64)
    K, M = len(log.t), ids.size
    poses = np.full((K, M, 3), np.nan)
    sizes = np.ones((M, 2))
    for k, o in enumerate(log.objects):
        if len(o):
            col = np.searchsorted(ids, o[:, OBJ["id"]].astype(np.int64))
            poses[k, col] = o[:, [OBJ["x"], OBJ["y"], OBJ["yaw"]]]
            sizes[col] = o[:, [OBJ["length"], OBJ["width"]]]
    return ids, poses, sizes


def row_names(predictors: Sequence[str], margins: Sequence[float]) -> List[str]:
    """Result rows: one per (predictor, ego-box margin); plain predictor names for one margin."""
    if len(margins) == 1:
        return list(predictors)
    return [f"{p}@{m:g}m" for p in predictors for m in margins]


def episode_scores(log: EpisodeLog, predictors: Sequence[str], sensor: str, window: int,
                   params: RiskParams, margins: Sequence[float] = (0.0,)) -> Dict[str, np.ndarray]:
    """Per row (see row_names) (K,) detector scores: max risk cost over the next `window` steps."""
    from ..core.perception.stage import PerceptionStage
    from ..core.prediction.stage import PredictionStage

    K = len(log.t)
    names = row_names(predictors, margins)
    out = {name: np.zeros(K) for name in names}
    timing = {name: 0.0 for name in names}
    stages = {name: PredictionStage(kind=name, T_f=T_F, dt=DT) for name in predictors if name != "oracle"}
    perception = PerceptionStage(sensor=sensor) if stages else None
    if "oracle" in predictors:
        o_ids, o_poses, o_sizes = _oracle_table(log)
        o_poses = np.concatenate([o_poses, np.full((T_F, o_ids.size, 3), np.nan)], axis=0)
    for k in range(K):
        ego = log.ego[k]
        plan = _ego_future(log, k, T_F)
        esize = ego[[EGO["length"], EGO["width"]]]
        graph = perception.step(Observation(t=float(log.t[k]), ego=ego, objects=log.objects[k])) if perception else None
        for name in predictors:
            if name == "oracle":
                now = log.objects[k]
                if not len(now):
                    continue
                col = np.searchsorted(o_ids, now[:, OBJ["id"]].astype(np.int64))
                pred = np.transpose(o_poses[k + 1:k + 1 + T_F, col], (1, 0, 2))
                sizes = o_sizes[col]
            else:
                p = stages[name].step(graph)
                if not len(p.ids):
                    continue
                pred, sizes = p.traj, p.sizes
            valid = np.all(np.isfinite(pred), axis=-1)
            for m in margins:
                row = name if len(margins) == 1 else f"{name}@{m:g}m"
                t0 = time.perf_counter()
                ra = assess_risk(plan, esize, pred, sizes, valid=valid, params=params, margin=m)
                timing[row] += time.perf_counter() - t0
                out[row][k] = float(np.max(ra.per_step_cost[:window]))
    out["_timing_s"] = np.array([timing[n] for n in names])
    return out


@dataclass(frozen=True)
class _Job:
    scenario: str
    policy: str
    seed: int
    vehicles: Optional[int]
    sensor: str
    predictors: tuple
    window: int
    near_miss_m: float
    params: RiskParams
    margins: tuple


def _run_job(job: _Job) -> Dict:
    one_thread()
    log = run_logged_episode(job.scenario, job.policy, job.seed, job.vehicles, job.sensor)
    events = near_miss_events(log, job.near_miss_m)
    scores = episode_scores(log, job.predictors, job.sensor, job.window, job.params, job.margins)
    return {"seed": job.seed, "outcome": log.outcome, "frames": len(log.t), "events": events,
            "labels": future_event_labels(events, job.window), "scores": scores}


# ----------------------------------------------------------------------------- summary
def _collision_warnings(results: List[Dict], name: str, threshold: float, window: int) -> Dict:
    warned, leads = 0, []
    n = 0
    for r in results:
        if r["outcome"] != "collision":
            continue
        n += 1
        s = r["scores"][name]
        K = len(s)
        lo = max(0, K - 1 - window)
        fire = np.nonzero((s[lo:K - 1] > 0) & (s[lo:K - 1] >= threshold))[0]
        if fire.size:
            warned += 1
            leads.append((K - 1 - (lo + fire[0])) * DT)
    return {"collisions": n, "warned": warned, "warned_rate": warned / n if n else float("nan"),
            "mean_lead_s": float(np.mean(leads)) if leads else float("nan")}


def summarise(results: List[Dict], names: Sequence[str], threshold: float, window: int) -> Dict:
    """Pooled frames of the episode results: per row the detector at `threshold`, the in-sample best F1,
    average precision, the threshold sweep, the collisions warned within `window` and the risk cost."""
    labels = np.concatenate([r["labels"] for r in results])
    rows = {}
    for i, name in enumerate(names):
        s = np.concatenate([r["scores"][name] for r in results])
        sweep = [detection_counts(s, labels, th) for th in sweep_thresholds()]
        best = max(sweep, key=lambda d: d["f1"])
        frames = sum(r["frames"] for r in results)
        rows[name] = {
            "at_threshold": detection_counts(s, labels, threshold),
            "best_f1_in_sample": best,
            "average_precision": average_precision(s, labels),
            "sweep": [{k: d[k] for k in ("threshold", "precision", "recall", "f1", "tp", "fp", "fn")} for d in sweep],
            "collisions": _collision_warnings(results, name, threshold, window),
            "assess_risk_us_per_frame": 1e6 * sum(float(r["scores"]["_timing_s"][i]) for r in results) / max(frames, 1),
        }
    return {"frames": int(labels.size), "positive_frames": int(labels.sum()),
            "positive_rate": float(labels.mean()) if labels.size else float("nan"), "rows": rows}


def plot_pr(rec: Dict, path: str) -> None:
    """Precision-recall curve per row of a risk_eval record (* = the threshold), PNG written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    for name, row in rec["rows"].items():
        pts = [(d["recall"], d["precision"]) for d in row["sweep"] if np.isfinite(d["precision"])]
        if pts:
            r, p = zip(*pts)
            ax.plot(r, p, marker=".", label=f"{name} (AP {row['average_precision']:.2f})")
        at = row["at_threshold"]
        if np.isfinite(at["precision"]) and np.isfinite(at["recall"]):
            ax.plot(at["recall"], at["precision"], "k*", ms=9)
    ax.set_xlabel("recall"); ax.set_ylabel("precision"); ax.set_xlim(0, 1); ax.set_ylim(0, 1.02)
    ax.set_title(f"risk detector, {rec['scenario']}: event within {rec['window_s']:g} s "
                 f"(* = threshold {rec['threshold']:g})", fontsize=9)
    ax.grid(alpha=0.3); ax.legend(fontsize=8)
    fig.tight_layout()
    import io

    from ..core.files import atomic_write_bytes

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def risk_eval(scenario: str, episodes: int, seed_start: int, policy: str = "idm", vehicles: Optional[int] = None,
              sensor: str = "front", predictors: Sequence[str] = ("cv", "ctrv", "oracle"),
              threshold: float = DEFAULT_THRESHOLD, window_s: float = 2.0, near_miss_m: float = 1.0,
              params: RiskParams = RiskParams(), margins: Optional[Sequence[float]] = None, workers: int = 1,
              progress: bool = True) -> Dict:
    """Run the protocol of the module docstring; margins [m] default (DEFAULT_MARGIN_M,), one row
    per (predictor, margin). Returns the JSON record (see format_table for the headline)."""
    from tqdm import tqdm

    bad = [p for p in predictors if p not in PREDICTORS]
    if bad:
        raise ValueError(f"unknown predictor(s) {bad}; choose from {PREDICTORS}")
    if episodes < 1:
        raise ValueError("episodes must be >= 1")
    window = int(round(window_s / DT))
    if not 1 <= window <= T_F:
        raise ValueError(f"window_s must be in [{DT}, {T_F * DT}] s, got {window_s}")
    margins = tuple(float(m) for m in (margins if margins else (DEFAULT_MARGIN_M,)))
    if any(not (np.isfinite(m) and m >= 0) for m in margins):
        raise ValueError(f"margins must be >= 0, got {margins}")
    jobs = [_Job(scenario, policy, seed_start + i, vehicles, sensor, tuple(predictors), window, near_miss_m, params,
                 margins) for i in range(episodes)]
    results: List[Dict] = []
    bar = tqdm(total=len(jobs), desc=f"risk-eval {scenario}", unit="ep", disable=not progress)
    t0 = time.time()

    def _collect(it):
        for r in it:
            results.append(r)
            bar.update(1)
            bar.set_postfix(pos=int(sum(x["labels"].sum() for x in results)))

    if workers <= 1:
        _collect(map(_run_job, jobs))
    else:
        with local_pool(workers) as pool:
            _collect(pool.map(_run_job, jobs))
    bar.close()
    rec = {"scenario": scenario, "policy": policy, "episodes": episodes, "seed_start": seed_start,
           "vehicles": vehicles, "sensor": sensor, "predictors": list(predictors), "threshold": threshold,
           "window_s": window * DT, "near_miss_m": near_miss_m, "horizon_s": T_F * DT,
           "risk_params": {"d_floor_m": params.d_floor_m, "time_decay_s": params.time_decay_s,
                           "margins_m": list(margins), "dt": params.dt},
           "ego_path": "realised future of the ego (baseline driver has no explicit plan)",
           "outcomes": {o: sum(r["outcome"] == o for r in results) for o in sorted({r["outcome"] for r in results})},
           "episodes_detail": [{"seed": r["seed"], "outcome": r["outcome"], "frames": r["frames"],
                                "event_frames": int(r["events"].sum())} for r in results],
           "wall_s": round(time.time() - t0, 1)}
    rec.update(summarise(results, row_names(predictors, margins), threshold, window))
    return rec


def _f(x) -> str:
    return "n/a" if x is None or not np.isfinite(x) else f"{x:.3f}"


def format_table(rec: Dict) -> str:
    """The headline of a risk_eval record: precision, recall, F1, AP and collisions warned per row."""
    lines = [f"risk-eval {rec['scenario']} ({rec['episodes']} ep, {rec['frames']} frames, "
             f"{rec['positive_frames']} positive, threshold {rec['threshold']:g}, window {rec['window_s']:g} s, "
             f"ego margin(s) {','.join(f'{m:g}' for m in rec['risk_params']['margins_m'])} m)",
             f"{'row':<12}{'prec.':>8}{'recall':>8}{'F1':>7}{'AP':>7}{'coll.warned':>13}{'best-F1 thr':>13}"]
    for name, row in rec["rows"].items():
        a, c, b = row["at_threshold"], row["collisions"], row["best_f1_in_sample"]
        lines.append(f"{name:<12}{_f(a['precision']):>8}{_f(a['recall']):>8}{_f(a['f1']):>7}"
                     f"{_f(row['average_precision']):>7}{c['warned']:>7d}/{c['collisions']:<5d}{b['threshold']:>13.3g}")
    return "\n".join(lines)


def finite_or_none(o):
    """NaN/inf -> None so the record is strict JSON (NaN precision = nothing fired)."""
    if isinstance(o, dict):
        return {k: finite_or_none(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [finite_or_none(v) for v in o]
    if isinstance(o, (float, np.floating)) and not np.isfinite(o):
        return None
    return o
