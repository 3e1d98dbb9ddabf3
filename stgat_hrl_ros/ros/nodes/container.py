"""Several stage nodes in one process (like a ROS 2 component container), one event loop.

    python -m stgat_hrl_ros.ros.nodes.container perception_node prediction_node planner_node \
        risk_node controller_node --ros-args --params-file params/roundabout.yaml

Each node is exactly the node its own console script runs (same parameters, topics, diagnostics).
Between the nodes of the container, messages go over the local bus (ros/localbus.py, what rclcpp's
intra-process communication does; rclpy has none): a frame passes from stage to stage inside one
thread, and only the bridge <-> container hops use DDS. Every topic still reaches DDS for outside
tools that subscribe (with no outside reader an intermediate topic is not serialised at all).
Nodes are built in pipeline order (a subscriber must find its in-process publisher).
`stgat-hrl-launch --container` uses it for the five stage nodes.
"""
from __future__ import annotations

import sys
from typing import Callable, Dict, List, Optional

from ...config import STAGE_NODES
from ..node import run_nodes
from ..transport import enable_local_bus


def _factories() -> Dict[str, Callable]:
    from .controller_node import ControllerNode
    from .perception_node import PerceptionNode
    from .planner_node import PlannerNode
    from .prediction_node import PredictionNode
    from .risk_node import RiskNode

    return {c.NODE_NAME: c for c in (PerceptionNode, PredictionNode, PlannerNode, RiskNode, ControllerNode)}


def main(args: Optional[List[str]] = None) -> int:
    argv = list(sys.argv[1:] if args is None else args)
    cut = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    names, ros_args = argv[:cut], argv[cut:]
    unknown = [n for n in names if n not in STAGE_NODES]
    if not names or unknown:
        print(f"usage: container NODE... [--ros-args ...]; NODE in {STAGE_NODES}; unknown: {unknown}",
              file=sys.stderr)
        return 2
    enable_local_bus()
    fac = _factories()
    return run_nodes([fac[n] for n in sorted(set(names), key=STAGE_NODES.index)], ["container"] + ros_args)


if __name__ == "__main__":
    sys.exit(main())
