"""`stgat-hrl` entry point. Each cli module contributes its subcommands via `register()`;
`bench` targets come from `register_bench()` so one tool owns one concern."""
from __future__ import annotations

import argparse
import importlib
import sys
from typing import List, Optional

# modules that contribute subcommands (register) and/or bench targets (register_bench)
_MODULES = (
    "stgat_hrl_ros.cli.evaluate",
    "stgat_hrl_ros.cli.sim_tools",
    "stgat_hrl_ros.cli.predictor_tools",
    "stgat_hrl_ros.cli.rl_tools",
    "stgat_hrl_ros.cli.risk_tools",
    "stgat_hrl_ros.cli.train_tools",
    "stgat_hrl_ros.cli.validate_tools",
    "stgat_hrl_ros.cli.graph_tools",
    "stgat_hrl_ros.cli.failure_tools",
    "stgat_hrl_ros.cli.stress_tools",
    "stgat_hrl_ros.cli.fault_tools",
    "stgat_hrl_ros.cli.parity_tools",
    "stgat_hrl_ros.cli.soak_tools",
    "stgat_hrl_ros.cli.fuzz_tools",
    "stgat_hrl_ros.cli.bag_tools",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="stgat-hrl", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    bench = sub.add_parser("bench", help="benchmarks that print ratios against an in-process baseline")
    bench_sub = bench.add_subparsers(dest="target", required=True)
    for name in _MODULES:
        mod = importlib.import_module(name)
        if hasattr(mod, "register"):
            mod.register(sub)
        if hasattr(mod, "register_bench"):
            mod.register_bench(bench_sub)
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv          # the command line as given (recorded where a result keeps its command)
    rc = args.func(args)
    return int(rc or 0)


if __name__ == "__main__":
    sys.exit(main())
