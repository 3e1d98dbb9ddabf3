"""Several stage nodes in one process (like a ROS 2 component container), one event loop.

    python -m stgat_hrl_ros.ros.container perception_node prediction_node planner_node risk_node \
        controller_node --ros-args --params-file params/roundabout.yaml

Each node is exactly the node its own console script runs (same parameters, topics, diagnostics).
Between the nodes of the container, messages go over common.LocalBus (in-process delivery, what
rclcpp's intra-process communication does; rclpy has none): a frame passes from stage to stage
inside one thread, and only the bridge <-> container hops use DDS. The frame-carrying
subscriptions of all nodes are taken by the process's one DataLoop (ros/dataloop.py), which also
answers their parameter services. Every topic still reaches DDS for outside tools that subscribe
(with no outside reader an intermediate topic is not serialised at all). Nodes are built in
pipeline order (a subscriber must find its in-process publisher). `stgat-hrl-launch --container`
uses it for the five stage nodes.
"""
from __future__ import annotations

import sys
from typing import Callable, Dict, List, Optional

import rclpy
from rclpy.executors import ExternalShutdownException

from .common import ParameterError, enable_local_bus
from .dataloop import spin_node

CONTAINABLE = ("perception_node", "prediction_node", "planner_node", "risk_node", "controller_node")


def _factories() -> Dict[str, Callable]:
    from .controller_node import ControllerNode
    from .perception_node import PerceptionNode
    from .planner_node import PlannerNode
    from .prediction_node import PredictionNode
    from .risk_node import RiskNode

    return {"perception_node": PerceptionNode, "prediction_node": PredictionNode, "planner_node": PlannerNode,
            "risk_node": RiskNode, "controller_node": ControllerNode}


def main(args: Optional[List[str]] = None) -> int:
    import os

    argv = list(sys.argv[1:] if args is None else args)
    cut = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    names, ros_args = argv[:cut], argv[cut:]
    unknown = [n for n in names if n not in CONTAINABLE]
    if not names or unknown:
        print(f"usage: container NODE... [--ros-args ...]; NODE in {CONTAINABLE}; unknown: {unknown}",
              file=sys.stderr)
        return 2
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    nodes = []
    rc = 0
    try:
        rclpy.init(args=["container"] + ros_args)
        fac = _factories()
        enable_local_bus()
        for n in sorted(set(names), key=CONTAINABLE.index):
            try:
                node = fac[n]()
            except ParameterError as e:
                print(f"[{n}] {e}", file=sys.stderr, flush=True)
                return 2
            nodes.append(node)
        spin_node(nodes)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # rclpy's RCLError: SIGINT shut the context down while the event loop was building its wait
        # set (seen at the end of a launcher run); after a shutdown that is a clean stop
        if rclpy.ok():
            raise
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return rc


if __name__ == "__main__":
    sys.exit(main())
