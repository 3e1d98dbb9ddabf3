"""`stgat-hrl bench graph` (benchmarks/bench_graph.py), a short run: the ratio is taken against the
in-process stack timed in the bridge on the same frames, and that stack sent the graph's commands."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow      # runs the node graph

REPO = Path(__file__).resolve().parents[2]


def test_bench_graph_ratio_uses_the_interleaved_in_process_baseline(tmp_path):
    out = tmp_path / "bench.json"
    r = subprocess.run([sys.executable, str(REPO / "benchmarks" / "bench_graph.py"), "--scenario", "fiveway",
                        "--vehicles", "20", "--frames", "40", "--layout", "container", "--json", str(out)],
                       capture_output=True, text=True, timeout=300, start_new_session=True, env=dict(os.environ))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    rec = json.loads(out.read_text())
    g = rec["graph_container"]
    base = g["in_process_interleaved"]
    assert g["n"] == base["n"] == rec["in_process"]["n"] >= 40      # every frame timed on both sides
    assert g["in_process_mismatches"] == 0 and g["sync_timeouts"] == 0
    assert abs(g["ratio"]["p50"] - g["p50_ms"] / base["p50_ms"]) < 1e-9
    assert abs(g["ratio_vs_alone"]["p50"] - g["p50_ms"] / rec["in_process"]["p50_ms"]) < 1e-9
    assert 0 < base["p50_ms"] < g["p50_ms"]       # the graph adds at least a DDS round trip
    assert "interleaved in the bridge" in r.stdout and "commands differing 0" in r.stdout


def test_bridge_counts_frames_where_its_in_process_stack_disagrees_with_the_graph(tmp_path):
    """The mismatch counter is live: a bridge whose in-process copy is another policy (idm) than the
    graph's stages (classical) must see different commands."""
    from stgat_hrl_ros.ros.launcher import run_graph

    lat = tmp_path / "lat.json"
    rec = run_graph("fiveway", "classical", 1, 11, str(tmp_path / "e.json"),
                    overrides={"sim_bridge_node": {"latency_log": str(lat), "latency_baseline": True,
                                                   "policy": "idm", "time_limit_s": 4.0}},
                    verbose=False)
    data = json.loads(lat.read_text())
    frames = rec["graph"]["frames"]
    assert len(data["latency_ms"]) == len(data["in_process_ms"]) == frames > 10
    assert 0 < data["in_process_mismatches"] <= frames
