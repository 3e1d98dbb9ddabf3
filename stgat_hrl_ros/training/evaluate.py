"""In-process evaluation of the hierarchical policies on the test seeds (>= 100000, never used in
training), with the same episode loop and record as `stgat-hrl evaluate` (evaluation.summarise),
usable before the policies are registered in policies.py:

    python -m stgat_hrl_ros.training.evaluate --policy gat-hrl --scenario roundabout --episodes 50 \
        --seed-start 100000 --json out.json [--planner-weights P --controller-weights C]
"""
from __future__ import annotations

import argparse
import json
import os
import time
from collections import Counter


def build_driver(policy: str, scenario: str, sensor: str = "front", planner_weights=None, controller_weights=None,
                 flat_weights=None, context=None, risk_prediction=None, stgat_weights=None):
    from ..drivers.classical import ClassicalStack
    from ..drivers.learned import FlatSacDriver, GatHrlStack

    if policy == "gat-hrl":
        return GatHrlStack(scenario=scenario, sensor=sensor, context=context or "stgat",
                               planner_weights=planner_weights, controller_weights=controller_weights,
                               stgat_weights=stgat_weights, risk_prediction=risk_prediction)
    if policy == "hrl-mlp":
        return GatHrlStack(scenario=scenario, sensor=sensor, context="mlp",
                               planner_weights=planner_weights, controller_weights=controller_weights)
    if policy == "flat-sac":
        return FlatSacDriver(scenario=scenario, sensor=sensor, weights=flat_weights)
    if policy == "classical":
        return ClassicalStack(scenario=scenario, sensor=sensor)
    raise ValueError(f"unknown policy {policy!r}")


def run(policy: str, scenario: str, episodes: int, seed_start: int, progress: bool = True, **kw):
    from tqdm import tqdm

    from ..evaluation.records import summarise
    from ..evaluation.runner import drive_episode
    from ..sim import make_env

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)
    env = make_env(scenario)
    drv = build_driver(policy, scenario, **kw)
    details = []
    t0 = time.time()
    bar = tqdm(range(episodes), desc=f"{policy}@{scenario}", disable=not progress)
    for i in bar:
        details.append(drive_episode(env, drv, seed_start + i))
        bar.set_postfix(success=f"{sum(d['outcome'] == 'success' for d in details) / len(details):.3f}")
    weights = {}
    for name, obj in (("planner", getattr(getattr(drv, "planner", None), "policy", None)),
                      ("controller", getattr(getattr(drv, "controller", None), "policy", None)),
                      ("flat", getattr(drv, "net", None))):
        if getattr(obj, "sha256", None):
            weights[name] = obj.sha256
    rec = summarise(scenario, policy, seed_start, details, sensor=kw.get("sensor", "front"), vehicles=None,
                    wall_s=round(time.time() - t0, 1), outcomes=dict(Counter(d["outcome"] for d in details)),
                    weights_sha256=weights, options={k: str(v) for k, v in kw.items()})
    return rec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--policy", required=True, choices=("gat-hrl", "hrl-mlp", "flat-sac", "classical"))
    ap.add_argument("--scenario", required=True, choices=("roundabout", "fiveway"))
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--seed-start", type=int, default=100000)
    ap.add_argument("--planner-weights")
    ap.add_argument("--controller-weights")
    ap.add_argument("--flat-weights")
    ap.add_argument("--context", help="gat-hrl only: override the planner context (default stgat)")
    ap.add_argument("--risk-prediction", choices=("cv", "ctrv", "stgat"), help="gat-hrl: risk-module predictor")
    ap.add_argument("--stgat-weights")
    ap.add_argument("--json")
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    if a.seed_start < 100000:
        ap.error("test seeds must be >= 100000 (training uses < 100000)")
    kw = {k: v for k, v in dict(planner_weights=a.planner_weights, controller_weights=a.controller_weights,
                                 flat_weights=a.flat_weights, context=a.context, risk_prediction=a.risk_prediction,
                                 stgat_weights=a.stgat_weights).items() if v is not None}
    rec = run(a.policy, a.scenario, a.episodes, a.seed_start, progress=not a.no_progress, **kw)
    if a.json:
        from ..core.files import atomic_write_json

        atomic_write_json(a.json, rec)
    print(json.dumps({k: v for k, v in rec.items() if k != "episodes_detail"}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
