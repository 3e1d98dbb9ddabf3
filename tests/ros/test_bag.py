"""rosbag2 (MCAP) recording and replay (ros/bag.py): a recorded episode holds one message per
frame on the per-frame topics, standard types and definitions (/tf from /sim/tf), and replaying
its /sim/* topics through the five stage nodes gives the recorded commands back exactly."""
import json
import os
import subprocess
import sys

import pytest

pytest.importorskip("rosbags")

SCENARIO, SEED = "fiveway", 100_000


def test_stamp_of_a_serialized_header_and_topic_selection():
    from stgat_hrl_ros.ros import codecs
    from stgat_hrl_ros.ros.bag import _select, stamp_ns

    import numpy as np

    assert stamp_ns(codecs.encode_command(1_234_567_890_123, np.zeros(4), cdr=True)) == 1_234_567_890_123
    assert stamp_ns(b"\x00\x00\x00\x00" + bytes(20)) is None          # big endian: not read
    assert _select(["/clock", "/sim/a", "/sim/b/c", "/control/command"], ["/clock", "/sim/"]) == \
        ["/clock", "/sim/a", "/sim/b/c"]


def _run(cmd, timeout):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, start_new_session=True,
                          env=dict(os.environ))


@pytest.mark.slow
def test_recorded_episode_replays_through_the_stage_nodes_to_the_same_commands(tmp_path):
    from stgat_hrl_ros.ros.bag import bag_command_digests, info

    bag, rec = tmp_path / "bag", tmp_path / "rec.json"
    r = _run([sys.executable, "-m", "stgat_hrl_ros.ros.launcher", "--scenario", SCENARIO, "--episodes", "1",
              "--seed-start", str(SEED), "--json", str(rec), "--record", str(bag), "--no-camera"], 400)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    record = json.loads(rec.read_text())
    frames = record["episodes_detail"][0]["steps"]
    d = info(str(bag))
    assert d["storage"] == "mcap"
    topics = d["topics"]
    for t in ("/sim/ego/state", "/sim/objects", "/sim/tf", "/tf", "/control/command", "/risk/assessment",
              "/perception/graph"):
        assert topics[t][1] == frames, (t, topics[t], frames)     # one message per frame
    assert topics["/tf"][0] == "tf2_msgs/msg/TFMessage" and topics["/control/command"][0] == "sensor_msgs/msg/JointState"
    assert topics["/sim/ego/route"][1] == 1 and topics["/tf_static"][1] == 1
    recorded = bag_command_digests(str(bag))
    assert recorded == {SEED: record["graph"]["command_sha256"][str(SEED)]}
    # the replay: the bag's /clock + /sim/* into freshly started stage nodes, frame by frame
    out = tmp_path / "play.json"
    r = _run([sys.executable, "-m", "stgat_hrl_ros.cli.main", "bag", "play", str(bag), "--lockstep", "--topics",
              "/clock", "/sim/", "--stages", SCENARIO, "--json", str(out)], 400)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    played = json.loads(out.read_text())
    assert played["timeouts"] == 0 and played["commands"] == frames
    assert {int(k): v for k, v in played["digests"].items()} == recorded


def test_bag_tools_refuse_what_is_not_a_bag_naming_it(tmp_path):
    """bag info / play on a missing directory or one without metadata.yaml, and an unknown
    --stages scenario: an exit naming the problem, no traceback, no node started."""
    import subprocess
    import sys

    run = lambda *a: subprocess.run([sys.executable, "-m", "stgat_hrl_ros", "bag", *a],  # noqa: E731
                                    capture_output=True, text=True, timeout=120)
    for tool in ("info", "play"):
        r = run(tool, str(tmp_path / "none"))
        assert r.returncode != 0 and "not a rosbag2 directory (no such directory)" in r.stderr, r.stderr
        r = run(tool, str(tmp_path))
        assert r.returncode != 0 and "no metadata.yaml in it" in r.stderr and "Traceback" not in r.stderr
    r = run("play", str(tmp_path), "--stages", "fivway")
    assert r.returncode != 0 and "invalid choice: 'fivway'" in r.stderr
