"""One node of the graph under `ros2 launch`, with the parameters the whole graph would give it
(the same node table as graph.launch.py and stgat-hrl-launch: ros/launcher.graph_table): to run,
restart or debug one stage beside a graph started otherwise, or beside `stgat-hrl bag play`.

    ros2 launch stgat_hrl_ros node.launch.py node:=planner_node scenario:=fiveway
    ros2 launch stgat_hrl_ros node.launch.py node:=controller_node policy:=classical namespace:=/car1

Arguments: node (one of the graph's nodes, config.NODES), scenario, policy, sensor, namespace,
params_file. The launch ends when the node exits.
"""
from stgat_hrl_ros.config import DEFAULT_POLICY, PLANNER_NODE, SCENARIOS, SENSORS
from stgat_hrl_ros.ros.launch_actions import COMMON_ARGUMENTS

ARGUMENTS = {"node": (PLANNER_NODE, "the node to start (config.NODES)"), **COMMON_ARGUMENTS}


def table(node=PLANNER_NODE, scenario=SCENARIOS[0], policy=DEFAULT_POLICY, sensor=SENSORS[0], params_file="",
          namespace="", **_):
    """The one-entry node table for these launch arguments; ValueError for a node the graph has not."""
    from stgat_hrl_ros.config import NODES
    from stgat_hrl_ros.ros.launcher import graph_table

    if node not in NODES:
        raise ValueError(f"node {node!r} is not one of the graph's: {', '.join(NODES)}")
    specs = graph_table(scenario, [p for p in params_file.split(":") if p], namespace=namespace, policy=policy,
                        sensor=sensor)
    return [s for s in specs if s.name == node]


def _nodes(context, *_, **__):
    from launch.substitutions import LaunchConfiguration

    from stgat_hrl_ros.ros.launch_actions import node_actions

    args = {k: context.perform_substitution(LaunchConfiguration(k)) for k in ARGUMENTS}
    return node_actions(table(**args), end_with=args["node"])


def generate_launch_description():
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction

    from stgat_hrl_ros.ros.launch_actions import discovery_environment

    return LaunchDescription(
        [DeclareLaunchArgument(k, default_value=d, description=h) for k, (d, h) in ARGUMENTS.items()]
        + discovery_environment() + [OpaqueFunction(function=_nodes)])
