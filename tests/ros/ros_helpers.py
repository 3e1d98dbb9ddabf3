"""Helpers shared by the ROS tests (a uniquely named module: `conftest` names clash across dirs)."""
import sys
import time


def node_cmd(module: str, *ros_args: str):
    """argv that runs one node module with ROS arguments."""
    return [sys.executable, "-m", f"stgat_hrl_ros.ros.nodes.{module}", "--ros-args", *ros_args]


def spin_until(node, pred, timeout: float, step: float = 0.02) -> bool:
    """Spin `node` until pred() is true or `timeout` [s] passed; returns pred()."""
    import rclpy

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=step)
        if pred():
            return True
    return pred()


def command_digest(env, driver, seed: int):
    """Drive one seeded episode in-process (evaluation.runner.drive_episode, the loop the bridge
    runs): (sha256 of the applied float64 commands, outcome, sim time [s] rounded to 1 ms, steps)
    -- what the bridge records per seed."""
    from stgat_hrl_ros.evaluation.runner import drive_episode

    d = drive_episode(env, driver, seed, command_sha256=True)
    return d["command_sha256"], d["outcome"], d["sim_time_s"], d["steps"]


def launch_episode(tmp_path, scenario: str, seed: int, time_limit: float, *args: str, timeout: float = 240):
    """`stgat-hrl-launch` for one episode of `seed` in `scenario` (time limit [s], no camera, node
    logs in tmp_path/logs) with the extra `args`; the evaluation record it wrote. Fails with the
    launcher's output and the logs' tails unless it exited 0."""
    import json
    import subprocess

    from stgat_hrl_ros.ros.launcher import stop_process

    over = tmp_path / "over.yaml"
    over.write_text(f"sim_bridge_node:\n  ros__parameters:\n    time_limit_s: {time_limit}\n")
    cmd = [sys.executable, "-m", "stgat_hrl_ros.ros.launcher", "--scenario", scenario, "--episodes", "1",
           "--seed-start", str(seed), "--json", str(tmp_path / "e.json"), "--params-file", str(over), "--no-camera",
           "--log-dir", str(tmp_path / "logs"), *args]
    p = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        out, _ = p.communicate(timeout=timeout)
    finally:
        stop_process(p)
    logs = {f.name: f.read_text()[-2000:] for f in (tmp_path / "logs").glob("*.log")}
    assert p.returncode == 0, (out[-3000:], logs)
    return json.loads((tmp_path / "e.json").read_text())


def launch_lines(tmp_path, over_yaml: str, *args: str):
    """`stgat-hrl-launch --scenario fiveway --policy classical --no-camera` (own session, node logs
    in tmp_path/logs) with `over_yaml` as an extra parameter file and the extra `args`; returns
    (process, the list its output lines are collected in, by a reader thread)."""
    from stgat_hrl_ros.ros.launcher import start_launcher

    over = tmp_path / "over.yaml"
    over.write_text(over_yaml)
    return start_launcher(["--scenario", "fiveway", "--policy", "classical", "--json", str(tmp_path / "out.json"),
                           "--params-file", str(over), "--no-camera", "--log-dir", str(tmp_path / "logs"), *args])


def started_pids(lines):
    """{node: pid} from the launcher's output ({} before its 'started' line)."""
    from stgat_hrl_ros.ros.launcher import node_pids

    return node_pids(lines)


