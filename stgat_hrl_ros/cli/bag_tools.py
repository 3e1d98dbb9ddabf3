"""`stgat-hrl record` and `stgat-hrl bag info|play`: rosbag2 (MCAP) recording and replay through
the pure-Python `rosbags` package (ros/bag.py; pip install 'stgat_hrl_ros[bags]')."""
from __future__ import annotations

import argparse
import json
import os
import sys
from typing import List, Optional

from ..config import DEFAULT_POLICY, GRAPH_POLICIES, SCENARIOS


def _ros_env() -> None:
    """DDS stays on this machine unless the user chose otherwise (as stgat-hrl-launch)."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def cmd_record(args) -> int:
    _ros_env()
    from ..ros.bag import record

    try:
        record(args.out, args.topics or None, duration=args.duration, namespace=args.namespace)
    except ValueError as e:
        print(f"stgat-hrl record: {e}", file=sys.stderr)
        return 2
    return 0


def cmd_info(args) -> int:
    from ..ros.bag import bag_command_digests, format_info, info

    _bag_dir(args.dir)
    d = info(args.dir)
    print(format_info(d))
    if args.digests:
        print("command_sha256:", json.dumps(bag_command_digests(args.dir), sort_keys=True))
    return 0


def cmd_play(args) -> int:
    _ros_env()
    from ..ros.bag import play

    stages = None
    _bag_dir(args.dir)
    if args.json:
        _writable(args.json)
    if args.stages:   # the five stage nodes of the launcher's node table (no bridge: the bag is the sim)
        from ..ros.launcher import GraphLauncher, graph_env

        os.environ.update(graph_env())
        try:
            stages = GraphLauncher(args.stages, 1, 0, None, policy=args.policy, verbose=False)
        except (OSError, ValueError) as e:
            raise SystemExit(f"stgat-hrl bag play --stages {args.stages}: {e}")
    try:
        if stages is not None:
            stages.start_stages()     # inside the try: a node that fails to start stops the ones already up
        out = play(args.dir, args.topics or None, lockstep=args.lockstep, rate=args.rate,
                   command_timeout_s=args.command_timeout_s)
    finally:
        if stages is not None:
            stages.shutdown()
    if args.lockstep:
        print("command_sha256:", json.dumps(out["digests"], sort_keys=True))
    if args.json:
        from ..core.files import atomic_write_json

        atomic_write_json(args.json, out)
    return 0 if out["timeouts"] == 0 else 1


def _bag_dir(path: str) -> None:
    """Exit naming the problem unless `path` is a rosbag2 directory (its metadata.yaml)."""
    if not os.path.isfile(os.path.join(path, "metadata.yaml")):
        why = "no such directory" if not os.path.exists(path) else "no metadata.yaml in it"
        raise SystemExit(f"{path}: not a rosbag2 directory ({why})")


def _writable(path: str) -> None:
    from ..core.files import check_writable

    try:
        check_writable(path)
    except ValueError as e:
        raise SystemExit(f"--json: {e}")


def _record_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="rosbag2 directory to create (MCAP storage)")
    p.add_argument("--topics", nargs="*", default=[],
                   help="topics to record (names, or prefixes ending in '/', e.g. /sim/); default: every topic "
                        "of msg_schemas/")
    p.add_argument("--duration", type=float, default=None, help="[s] stop after this long (default: Ctrl-C)")
    p.add_argument("--namespace", default="", help="record the stack under this namespace (e.g. /car1); the bag "
                   "holds its topics under their own names")


def register(sub: argparse._SubParsersAction) -> None:
    r = sub.add_parser("record", help="record the graph's topics into a rosbag2 (MCAP) directory")
    _record_args(r)
    r.set_defaults(func=cmd_record)
    b = sub.add_parser("bag", help="rosbag2 tools: info, play")
    bs = b.add_subparsers(dest="bag_command", required=True)
    i = bs.add_parser("info", help="storage, duration, topics with types and message counts")
    i.add_argument("dir")
    i.add_argument("--digests", action="store_true", help="also the recorded commands' sha256 per seed")
    i.set_defaults(func=cmd_info)
    p = bs.add_parser("play", help="publish the recorded topics (with their /clock)")
    p.add_argument("dir")
    p.add_argument("--topics", nargs="*", default=[], help="names or prefixes ending in '/'; default: all")
    p.add_argument("--lockstep", action="store_true",
                   help="frame by frame: publish a frame, wait for its /control/command (re-runs the stage nodes "
                        "on the recorded drive; prints the returned commands' sha256 per seed)")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed without --lockstep")
    p.add_argument("--command-timeout-s", type=float, default=10.0)
    p.add_argument("--stages", default=None, metavar="SCENARIO", choices=SCENARIOS,
                   help="start the five stage nodes for SCENARIO first (the launcher's node table, no bridge) and "
                        "stop them after the replay")
    p.add_argument("--policy", default=DEFAULT_POLICY, choices=GRAPH_POLICIES,
                   help=f"with --stages: the graph policy (default {DEFAULT_POLICY})")
    p.add_argument("--json", default="", help="write {published, commands, digests, timeouts} here")
    p.set_defaults(func=cmd_play)


def main(argv: Optional[List[str]] = None) -> int:
    """`python -m stgat_hrl_ros.ros.bag record ...` (the launcher's recorder process)."""
    ap = argparse.ArgumentParser(prog="stgat-hrl")
    sub = ap.add_subparsers(dest="command", required=True)
    register(sub)
    args = ap.parse_args(argv)
    return int(args.func(args) or 0)
