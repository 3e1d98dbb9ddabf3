"""One module per node: each reads its parameters, converts messages (ros/codecs/), calls the core
stage it hosts (or, for the bridge, the simulator and the evaluation runner) and publishes.

A node process interrupted before it has joined ROS (SIGINT or SIGTERM while it still imports its
modules -- seconds of rclpy and torch on a loaded core -- or while it waits as a warm standby) exits
0 without a traceback: the handlers below are installed by this package's import, before any of
that, in node processes only (`python -m stgat_hrl_ros.ros.nodes.X`, or a node's console script);
ros.node.run_nodes puts the previous handlers back just before rclpy.init, whose own handlers then
stop the node cleanly."""
import os as _os
import signal as _signal
import sys as _sys
import threading as _threading

from ...config import NODES as _NODES

# signal -> the handler it had before this package was imported (empty where none were installed)
STARTUP_HANDLERS = {}


def _leave_before_joining(signum, frame):   # noqa: ARG001 - a signal handler's signature
    for stream in (_sys.stdout, _sys.stderr):
        try:
            stream.flush()
        except Exception:  # noqa: BLE001 - exiting anyway
            pass
    _os._exit(0)    # nothing joined, nothing to tear down; an exception here could be swallowed mid-import


def _started_as_a_node() -> bool:
    """This process runs a node module as its program: `python -m` is still locating it (argv[0] is
    "-m" while its packages are imported, Python's documented behaviour) or a node's console script."""
    arg0 = _sys.argv[0] if _sys.argv else ""
    return arg0 == "-m" or _os.path.basename(arg0) in _NODES


if _started_as_a_node() and _threading.current_thread() is _threading.main_thread():
    for _sig in (_signal.SIGINT, _signal.SIGTERM):
        STARTUP_HANDLERS[_sig] = _signal.signal(_sig, _leave_before_joining)


def restore_startup_handlers() -> None:
    """Give SIGINT / SIGTERM back the handlers they had before this package was imported (ros.node.
    run_nodes, just before rclpy.init)."""
    while STARTUP_HANDLERS:
        sig, handler = STARTUP_HANDLERS.popitem()
        _signal.signal(sig, handler)
