"""`stgat-hrl bench parity --against graph`: a synchronous graph's episodes against the in-process
run in the same process, command digests included (what a difference looks like:
tests/evaluation/test_parity.py)."""
import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow


def _bench(tmp_path, *extra):
    out = tmp_path / "parity.json"
    p = subprocess.run([sys.executable, "-m", "stgat_hrl_ros", "bench", "parity", "--scenario", "fiveway",
                        "--policy", "classical", "--episodes", "2", "--seed-start", "100000", "--time-limit-s", "12",
                        "--against", "graph", "--json", str(out), *extra], capture_output=True, text=True, timeout=600)
    return p, (json.loads(out.read_text()) if out.is_file() else None)


def test_graph_equals_in_process_with_digests(tmp_path):
    p, rec = _bench(tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
    assert rec["equal"] == rec["episodes"] == 2 and rec["digests_compared"] and rec["differ"] == []
    assert rec["time_limit_s"] == 12.0 and sum(rec["outcomes"].values()) == 2
