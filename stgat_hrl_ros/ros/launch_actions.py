"""The launch_ros actions of a node table (ros/launcher.graph_table): what launch/graph.launch.py
and launch/node.launch.py return. Imports launch / launch_ros only when called, so the rest of the
package never needs them (they are not on PyPI; a ROS install has them)."""
from __future__ import annotations

import os
import tempfile
from typing import Dict, List, Sequence

from ..config import DEFAULT_POLICY, SCENARIOS, SENSORS

# the launch arguments both launch files take: name -> (default, description)
COMMON_ARGUMENTS: Dict[str, tuple] = {
    "scenario": (SCENARIOS[0], f"{' | '.join(SCENARIOS)} (params/<scenario>.yaml)"),
    "policy": (DEFAULT_POLICY, "a graph policy (config.GRAPH_POLICIES)"),
    "sensor": (SENSORS[0], f"{' | '.join(SENSORS)} (each rig runs its own trained weights)"),
    "namespace": ("", "namespace of every node"),
    "params_file": ("", "extra parameter file(s), ':'-separated, applied last"),
}


def discovery_environment() -> List:
    """SetEnvironmentVariable actions: DDS on this machine unless the user set a range, one OpenMP thread."""
    from launch.actions import SetEnvironmentVariable

    env = []
    if not os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE"):
        env.append(SetEnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"))
    env.append(SetEnvironmentVariable("OMP_NUM_THREADS", os.environ.get("OMP_NUM_THREADS", "1")))
    return env


def node_actions(specs: Sequence, end_with: str = "") -> List:
    """One launch_ros Node per spec (its parameter files, then the run's overrides written to a
    temporary file); `end_with`: the launch shuts down when that node exits."""
    from launch.actions import EmitEvent, RegisterEventHandler
    from launch.event_handlers import OnProcessExit
    from launch.events import Shutdown
    from launch_ros.actions import Node

    from ..config import PACKAGE
    from .launcher import write_overrides

    tmp = tempfile.mkdtemp(prefix="stgat_hrl_launch_")
    override = write_overrides({s.name: s.parameters for s in specs}, os.path.join(tmp, "overrides.yaml"))
    actions, last = [], None
    for s in specs:
        node = Node(package=PACKAGE, executable=s.executable, name=s.name, namespace=s.namespace or None,
                    parameters=list(s.params_files) + [override], output="screen",
                    remappings=[("/clock", f"{s.namespace}/clock")] if s.namespace else None)
        actions.append(node)
        if s.name == end_with:
            last = node
    if last is not None:
        actions.append(RegisterEventHandler(OnProcessExit(target_action=last,
                                                          on_exit=[EmitEvent(event=Shutdown(reason=f"{end_with} exited"))])))
    return actions
