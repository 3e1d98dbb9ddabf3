"""ADE / FDE of ST-GAT weights under the three intent options of the simulator:
the other vehicles' eq. 1 p is their route's turn ("oracle"), the indicator they show
("signal", sim/signals.py) or 0 ("none"). The same held-out episodes for every option (the traffic
drives the same; only the objects' turn_signal field differs), one `predict_eval` per
(scenario, intent, weights), the episodes cached per intent.

    OMP_NUM_THREADS=1 python benchmarks/predict_eval_intent.py --episodes 40 --seed-start 200000 \\
        --weights default stgat_hrl_ros/weights/stgat_signals.pt --cache /tmp/intent_cache \\
        --json results/predict-eval-intent.json
"""
import argparse
import json
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

from stgat_hrl_ros.core.files import atomic_write_json
from stgat_hrl_ros.evaluation.prediction_metrics import predict_eval, threads

INTENTS = ("oracle", "signal", "none")
KEYS = ("ade_1s", "fde_1s", "ade_2s", "fde_2s", "ade_3s", "fde_3s")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenarios", nargs="+", default=["roundabout", "fiveway"])
    ap.add_argument("--episodes", type=int, default=40)
    ap.add_argument("--seed-start", type=int, default=200_000)
    ap.add_argument("--weights", nargs="+", default=["default"], help="'default' = stgat_default.pt, or .pt paths")
    ap.add_argument("--cache", required=True, help="episode cache; one sub-directory per intent")
    ap.add_argument("--stride", type=int, default=2)
    ap.add_argument("--json", required=True)
    args = ap.parse_args(argv)
    threads(1)
    rec = {"command": "OMP_NUM_THREADS=1 python benchmarks/predict_eval_intent.py " + " ".join(argv or sys.argv[1:]),
           "episodes": args.episodes, "seeds": [args.seed_start, args.seed_start + args.episodes - 1],
           "policy": "idm", "stride": args.stride, "radius_m": 50.0, "max_nodes": 16, "sensor": "none",
           "units": "m", "models": {}, "results": {}}
    for scen in args.scenarios:
        for intent in INTENTS:
            cache = os.path.join(args.cache, intent)
            row = {}
            for w in args.weights:
                t0 = time.time()
                res = predict_eval(scen, args.episodes, args.seed_start, weights=None if w == "default" else w,
                                   stride=args.stride, data_cache=cache, intent=intent)
                name = "stgat_default" if w == "default" else os.path.splitext(os.path.basename(w))[0]
                row[name] = {k: res["stgat"][k] for k in KEYS}
                rec["models"][name] = model_info(w, res["weights_sha256"])
                row[name]["weights_sha256"] = res["weights_sha256"]
                for base in ("cv", "ctrv"):     # kinematic baselines do not read p: the same for every intent
                    row[base] = {k: res[base][k] for k in KEYS}
                row["agents_frames"] = res["agents_frames"]
                if "signal" in res:
                    row["signal"] = res["signal"]
                print(f"{scen:10s} {intent:6s} {name:14s} ADE3 {res['stgat']['ade_3s']:.3f} FDE3 "
                      f"{res['stgat']['fde_3s']:.3f} ({time.time() - t0:.0f} s)", flush=True)
            rec["results"].setdefault(scen, {})[intent] = row
    atomic_write_json(args.json, rec)
    print(markdown(rec))
    return 0


def model_info(w: str, sha256: str) -> dict:
    """File, sha256 and the intent the weights were trained on (their manifest's `intent`;
    stgat_default.pt predates signals: trained with the route's turn, "oracle")."""
    from stgat_hrl_ros.core.prediction.stgat import DEFAULT_WEIGHTS

    path = DEFAULT_WEIGHTS if w == "default" else w
    with open(os.path.splitext(path)[0] + ".json") as f:
        man = json.load(f)
    return {"file": os.path.basename(path), "sha256": sha256, "trained_on_intent": man.get("intent", "oracle"),
            "init": man.get("training", {}).get("init")}


def markdown(rec) -> str:
    """One table per scenario: rows = model x intent, ADE / FDE at 1, 2, 3 s."""
    out = []
    for scen, by_intent in rec["results"].items():
        out += [f"**{scen}** (ADE / FDE, m)", "", "| model | p | ADE 1 s | FDE 1 s | ADE 2 s | FDE 2 s | ADE 3 s | FDE 3 s |",
                "|---|---|---|---|---|---|---|---|"]
        models = [m for m in next(iter(by_intent.values())) if m not in ("cv", "ctrv", "agents_frames", "signal")]
        for m in models:
            for intent, row in by_intent.items():
                out.append(f"| {m} | {intent} | " + " | ".join(f"{row[m][k]:.3f}" for k in KEYS) + " |")
        for base in ("cv", "ctrv"):
            row = next(iter(by_intent.values()))
            out.append(f"| {base} | (any) | " + " | ".join(f"{row[base][k]:.3f}" for k in KEYS) + " |")
        out.append("")
    return "\n".join(out)


if __name__ == "__main__":
    sys.exit(main())
