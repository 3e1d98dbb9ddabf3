"""Run the three learner benchmarks and write their JSON results into one folder.

    python benchmarks/bench_sac.py --out results/rl            # full budgets (~15-30 min on 2 cores)
    python benchmarks/bench_sac.py --out /tmp/rl --quick       # smoke budgets (~3 min)

Equivalent to:
    stgat-hrl bench sac-pendulum --steps 20000 --seed 0 --json OUT/sac_pendulum.json
    stgat-hrl bench wcsac-toy --steps 10000 --seeds 3 --json OUT/wcsac_toy.json
    stgat-hrl bench sac --json OUT/sac_speed.json
"""
from __future__ import annotations

import argparse
import os
import sys

from stgat_hrl_ros.cli.main import main as cli


def run(out: str, quick: bool) -> int:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    j = lambda name: os.path.join(out, name)  # noqa: E731
    rcs = [
        cli(["bench", "sac", "--json", j("sac_speed.json")] + (["--updates", "50", "--rounds", "3"] if quick else [])),
        cli(["bench", "sac-pendulum", "--seed", "0", "--no-progress", "--json", j("sac_pendulum.json"),
             "--steps", "6000" if quick else "20000"] + (["--learning-starts", "1000"] if quick else [])),
        cli(["bench", "wcsac-toy", "--no-progress", "--json", j("wcsac_toy.json"),
             "--steps", "8000" if quick else "10000", "--seeds", "1" if quick else "3"]),
    ]
    return max(rcs)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="results/rl")
    p.add_argument("--quick", action="store_true")
    a = p.parse_args()
    sys.exit(run(a.out, a.quick))
