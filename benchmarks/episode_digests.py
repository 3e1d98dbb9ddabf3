"""Per-seed outcome, step count and command sha256 of every policy in both scenarios: the check
that a refactoring leaves behaviour bit-identical (run before and after, on the same machine, and
compare the two files; never compare with a file made on another CPU).

    python benchmarks/episode_digests.py --out before.json [--episodes 20] [--intent oracle --limits 60,45]
    python benchmarks/episode_digests.py --out after.json ... && python benchmarks/episode_digests.py --compare before.json after.json
"""
from __future__ import annotations

import argparse
import json
import os
import sys


def digests(policies, episodes: int, seed_start: int, intent: str, limits) -> dict:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)
    from stgat_hrl_ros.config import SCENARIOS
    from stgat_hrl_ros.drivers.registry import make_driver
    from stgat_hrl_ros.evaluation.runner import drive_episode
    from stgat_hrl_ros.sim import make_env

    out = {}
    for scen, limit in zip(SCENARIOS, limits):
        env = make_env(scen, time_limit_s=limit, intent=intent)
        for pol in policies:
            drv = make_driver(pol, scenario=scen)
            for seed in range(seed_start, seed_start + episodes):
                d = drive_episode(env, drv, seed, command_sha256=True)
                out[f"{scen}/{pol}/{seed}"] = [d["outcome"], d["steps"], d["command_sha256"][:16]]
            print(scen, pol, flush=True)
    return out


def main(argv=None) -> int:
    from stgat_hrl_ros.config import POLICIES, TEST_SEED_START

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out")
    ap.add_argument("--compare", nargs=2, metavar=("A", "B"))
    ap.add_argument("--policies", default=",".join(POLICIES))
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--seed-start", type=int, default=TEST_SEED_START)
    ap.add_argument("--intent", default="signal", help="signal | oracle | none (sim.make_env)")
    ap.add_argument("--limits", default=None, help="[s] time limits per scenario, e.g. 60,45 (default: the sim's)")
    a = ap.parse_args(argv)
    if a.compare:
        x, y = (json.load(open(p)) for p in a.compare)
        same = sum(x[k] == y.get(k) for k in x)
        print(f"{same} of {len(x)} episodes identical (outcome, steps, command sha256)")
        return 0 if same == len(x) == len(y) else 1
    if not a.out:
        ap.error("--out or --compare")
    limits = [float(v) for v in a.limits.split(",")] if a.limits else [None, None]
    res = digests(a.policies.split(","), a.episodes, a.seed_start, a.intent, limits)
    from stgat_hrl_ros.core.files import atomic_write_json

    atomic_write_json(a.out, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
