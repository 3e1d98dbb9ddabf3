"""`stgat-hrl bench graph` (benchmarks/bench_graph.py), a short run: the ratio is taken against the
in-process stack timed in the bridge on the same frames, and that stack sent the graph's commands."""
import json
import os
import subprocess
import sys
from pathlib import Path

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
