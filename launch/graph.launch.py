"""The whole node graph under `ros2 launch`: the same node table as `stgat-hrl-launch`
(stgat_hrl_ros.ros.launcher.graph_table, defined once), one launch_ros Node per entry.

    ros2 launch stgat_hrl_ros graph.launch.py scenario:=fiveway episodes:=3 json:=/tmp/rec.json
    ros2 launch stgat_hrl_ros graph.launch.py scenario:=roundabout policy:=classical mode:=real_time

Arguments: scenario, policy, sensor, mode ('' = the parameter file's), episodes, seed_start,
namespace, params_file (extra parameter files, ':'-separated, applied last), json (the
evaluation record), record (a rosbag2 directory; see ros/README.md), camera (true/false),
risk_response (on/off: the risk-constrained response: core/anomaly.py's guard in risk_node and the
AEB hold behind a queued car in controller_node), aeb_hold (off/always/queue: that hold alone),
yield_gate (on/off: gap acceptance at yield lines, core.control.shield.YieldGate).
The launch ends when the bridge exits (its episodes are done). DDS stays on this machine:
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST unless already set (as stgat-hrl-launch).

`table(**arguments)` (no launch import) is what the unit test compares with the launcher's.
"""
import os

from stgat_hrl_ros.config import DEFAULT_POLICY, SCENARIOS, SENSORS, TEST_SEED_START
from stgat_hrl_ros.ros.launch_actions import COMMON_ARGUMENTS

ARGUMENTS = {   # name: (default, description)
    **COMMON_ARGUMENTS,
    "mode": ("", "synchronous | real_time ('' = the parameter file's)"),
    "episodes": ("1", "episodes to run"),
    "seed_start": (str(TEST_SEED_START), "seed of the first episode"),
    "json": ("", "path of the evaluation record the bridge writes ('' = none)"),
    "record": ("", "rosbag2 (MCAP) directory to record every topic into ('' = no recording)"),
    "camera": ("", "true | false: render /sim/camera/image ('' = the parameter file's)"),
    "risk_response": ("", "on | off: the learned stacks' risk-constrained response (core.anomaly and the AEB "
                          "hold behind a queued car; '' = off)"),
    "aeb_hold": ("", "off | always | queue: the learned stacks' AEB hold ('' = off, queue with the response)"),
    "yield_gate": ("", "on | off: gap acceptance at yield lines for gat-hrl / hrl-mlp ('' = the policy's default)"),
}


def table(scenario=SCENARIOS[0], policy=DEFAULT_POLICY, sensor=SENSORS[0], mode="", episodes="1",
          seed_start=str(TEST_SEED_START), params_file="", json="", camera="", record="", namespace="",
          risk_response="", aeb_hold="", yield_gate="", **_):
    """The node table for these launch arguments (strings, as launch gives them)."""
    from stgat_hrl_ros.ros.launcher import graph_table, launch_options

    cam = None if camera == "" else camera.lower() in ("1", "true", "yes")
    return graph_table(scenario, [p for p in params_file.split(":") if p], namespace=namespace, policy=policy,
                       sensor=sensor,
                       mode=mode or None, episodes=int(episodes), seed_start=int(seed_start),
                       json_path=os.path.abspath(json) if json else "", camera=cam, record=bool(record),
                       options=launch_options(risk_response, aeb_hold, yield_gate))


def _nodes(context, *_, **__):
    from launch.substitutions import LaunchConfiguration

    from stgat_hrl_ros.config import BRIDGE_NODE
    from stgat_hrl_ros.ros.launch_actions import node_actions

    args = {k: context.perform_substitution(LaunchConfiguration(k)) for k in ARGUMENTS}
    specs = table(**args)
    # the bridge exits when its episodes are done: end the launch with it
    actions = node_actions(specs, end_with=BRIDGE_NODE)
    if args["record"]:   # the bridge waits for the recorder's ready (require_nodes) before frame 0
        from launch.actions import ExecuteProcess

        from stgat_hrl_ros.ros.launcher import recorder_command

        actions.insert(0, ExecuteProcess(cmd=recorder_command(os.path.abspath(args["record"]), specs[0].namespace),
                                         output="screen", name="recorder"))
    return actions


def generate_launch_description():
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction

    from stgat_hrl_ros.ros.launch_actions import discovery_environment

    return LaunchDescription(
        [DeclareLaunchArgument(k, default_value=d, description=h) for k, (d, h) in ARGUMENTS.items()]
        + discovery_environment() + [OpaqueFunction(function=_nodes)])
