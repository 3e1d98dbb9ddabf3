"""Rendering and the sim CLI commands."""
import json

import numpy as np

from stgat_hrl_ros.cli.main import main
from stgat_hrl_ros.sim import make_env


def test_render_rgb_array():
    env = make_env("fiveway", render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert img.std() > 5          # not a blank frame


def test_cli_traffic_writes_json(tmp_path):
    out = tmp_path / "t.json"
    assert main(["traffic", "--scenario", "roundabout", "--sim-seconds", "20", "--seed", "1",
                 "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    for key in ("vehicles_spawned", "collisions", "vehicles_in_collisions", "collision_rate"):
        assert key in res
    assert res["sim_seconds"] == 20.0


def test_cli_render_writes_frames(tmp_path):
    assert main(["render", "--scenario", "fiveway", "--seed", "0", "--out", str(tmp_path),
                 "--max-frames", "5"]) == 0
    assert len(list(tmp_path.glob("frame_*.png"))) == 5
    assert (tmp_path / "fiveway_seed0.mp4").stat().st_size > 0


def test_cli_bench_sim_ratio(tmp_path):
    out = tmp_path / "b.json"
    assert main(["bench", "sim", "--scenario", "fiveway", "--steps", "60", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["ratio"] >= 3.0
    assert res["ours_steps_per_s"] > res["stock_steps_per_s"]
