"""Two complete stacks in one ROS domain under /car1 and /car2 (stgat-hrl-launch --namespace):
relative topic names, /clock and /diagnostics in the namespace, `/**/<node>` keys in the params
files. No crosstalk: each record equals the in-process run of its seed, bit for bit."""
import json
import os
import subprocess
import sys

import pytest

from stgat_hrl_ros.ros.launcher import stop_process

pytestmark = pytest.mark.slow      # two node graphs

SCENARIO = "fiveway"


def test_namespace_is_checked_and_reaches_every_node():
    from stgat_hrl_ros.ros.launcher import check_namespace, graph_table

    assert check_namespace("/car1/") == "/car1" and check_namespace("") == ""
    for bad in ("car1", "/1car", "/car-1"):
        with pytest.raises(ValueError, match="namespace"):
            check_namespace(bad)
    table = graph_table(SCENARIO, namespace="/car1")
    assert {s.namespace for s in table} == {"/car1"}
    assert table[0].ros_args() == ["-r", "__ns:=/car1", "-r", "/clock:=/car1/clock"]


def test_two_namespaced_stacks_share_a_domain_without_crosstalk(tmp_path):
    from ros_helpers import command_digest

    from stgat_hrl_ros.drivers.registry import make_driver
    from stgat_hrl_ros.sim import make_env

    runs = {"/car1": 100_000, "/car2": 100_001}
    procs = {}
    for ns, seed in runs.items():
        cmd = [sys.executable, "-m", "stgat_hrl_ros.ros.launcher", "--scenario", SCENARIO, "--episodes", "1",
               "--seed-start", str(seed), "--json", str(tmp_path / f"{ns[1:]}.json"), "--namespace", ns,
               "--no-camera"]
        procs[ns] = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True,
                                     env=dict(os.environ))   # one ROS_DOMAIN_ID for both (tests/conftest.py)
    try:
        outs = {ns: p.communicate(timeout=600)[0].decode(errors="replace") for ns, p in procs.items()}
    finally:
        for p in procs.values():
            stop_process(p)
    for ns, seed in runs.items():
        assert procs[ns].returncode == 0, outs[ns][-3000:]
        rec = json.loads((tmp_path / f"{ns[1:]}.json").read_text())
        env = make_env(SCENARIO)
        want, outcome, _, steps = command_digest(env, make_driver("gat-hrl", scenario=SCENARIO), seed)
        assert rec["graph"]["command_sha256"][str(seed)] == want, ns
        assert rec["episodes_detail"][0]["steps"] == steps and rec["graph"]["sync_timeouts"] == 0
