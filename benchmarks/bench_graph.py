"""Node-graph latency benchmark (same as `stgat-hrl bench graph`).

    python benchmarks/bench_graph.py --scenario roundabout --vehicles 20 --frames 1000 --json out.json
"""
import os
import sys

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from stgat_hrl_ros.cli.graph_tools import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
