"""ST-GAT inference time per frame on one CPU thread (same as `stgat-hrl bench predictor`).

    OMP_NUM_THREADS=1 python benchmarks/bench_predictor.py [--agents 8 16 32 64] [--reps 300]
"""
import argparse
import sys

from stgat_hrl_ros.cli.predictor_tools import cmd_bench

if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--agents", type=int, nargs="+", default=[8, 16, 32, 64])
    ap.add_argument("--reps", type=int, default=300)
    ap.add_argument("--weights", default=None)
    ap.add_argument("--json", default=None)
    sys.exit(cmd_bench(ap.parse_args()))
