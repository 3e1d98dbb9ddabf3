"""The smoke training configuration end to end (CI budget < 2 minutes): demo -> BC -> RL phases,
logs, learning-curve PNG, checkpoint, exported weights + manifest, and resume after a stop."""
import csv
import hashlib
import json
import os
import signal

import pytest

from stgat_hrl_ros.core.control.wcsac_controller import CONTROLLER_FIELDS
import numpy as np

from stgat_hrl_ros.core.weights import CriticNet, PolicyNet
from stgat_hrl_ros.training.loop import train

pytestmark = pytest.mark.slow      # training runs


def _rows(p):
    with open(p) as fh:
        return list(csv.DictReader(fh))


def _term_at(monkeypatch, n):
    """SIGTERM to this process at the n-th environment step of the training loop: a kill at a
    fixed point (a wall-time budget would stop at a different step on every machine)."""
    import stgat_hrl_ros.training.loop as loop

    real, calls = loop.store_step, [0]

    def step(*a, **k):
        calls[0] += 1
        if calls[0] == n:
            os.kill(os.getpid(), signal.SIGTERM)
        return real(*a, **k)

    monkeypatch.setattr(loop, "store_step", step)


def test_wall_time_budget_stops_checkpointed(tmp_path):
    man = train("controller", "both", 60, str(tmp_path), config="smoke", progress=False, max_wall_s=0.0)
    st = json.loads((tmp_path / "ckpt" / "state.json").read_text())
    assert man["complete"] is False and st["env_steps"] == 0


def test_controller_smoke_outputs_and_resume(tmp_path, monkeypatch):
    out = tmp_path / "ctrl"
    # killed (SIGTERM) part-way, in the demo phase ...
    _term_at(monkeypatch, 80)
    man = train("controller", "both", 60, str(out), config="smoke", progress=False)
    monkeypatch.undo()
    st = json.loads((out / "ckpt" / "state.json").read_text())
    assert man["complete"] is False and st["env_steps"] == 80 and st["phase"] == "demo"
    # ... resumed to completion from the checkpoint ...
    man = train("controller", "both", 60, str(out), resume=True, config="smoke", progress=False)
    st1 = json.loads((out / "ckpt" / "state.json").read_text())
    assert man["complete"] is True and st1["rl_steps"] == 60 and st1["demo_steps"] == 150
    # ... and extended with more RL steps (optimizer, buffers and counters carry on)
    man = train("controller", "both", 120, str(out), resume=True, config="smoke", progress=False)
    st2 = json.loads((out / "ckpt" / "state.json").read_text())
    assert man["complete"] is True
    assert st2["rl_steps"] == 120 and st2["demo_steps"] == 150
    assert st2["env_steps"] == st2["demo_steps"] + st2["rl_steps"]
    assert st2["updates"] == 120 // 4 and st2["episodes"] >= st1["episodes"] >= st["episodes"]
    seeds = [int(r["seed"]) for r in _rows(out / "train.csv")]
    assert len(seeds) == len(set(seeds)) and all(1000 <= s < 100000 for s in seeds)
    for f in ("train.csv", "updates.csv", "eval.csv", "curves.png", "ckpt/agent.pt", "ckpt/replay.npz"):
        assert (out / f).is_file(), f
    ev = _rows(out / "eval.csv")
    assert [r["phase"] for r in ev][0] == "bc" and len(ev) >= 2
    assert all(0.0 <= float(r["success_rate"]) <= 1.0 for r in ev)
    w = out / "weights" / "hrl_controller_none_both.pt"
    m = json.loads(w.with_suffix(".json").read_text())
    assert m["sha256"] == hashlib.sha256(w.read_bytes()).hexdigest()
    assert m["stage"] == "controller" and m["context"] == "none" and m["obs_dim"] == len(CONTROLLER_FIELDS)
    assert m["val_seeds"] == [50000] and m["train_seeds"][0] == 1000
    net = PolicyNet(w, expect={"stage": "controller"})
    assert net.obs_dim == len(CONTROLLER_FIELDS) and net.act_dim == 3
    # the critics travel with the actor: Q_reward,1..2 and WCSAC's Q_safe,1..2, as trained
    crit = CriticNet(w)
    obs = np.zeros((5, net.obs_dim))
    q = crit.q(obs, np.stack([net(o) for o in obs]))
    assert crit.n == 4 and q.shape == (4, 5) and np.isfinite(q).all()
    # the constraint's activity is logged with the updates, the logs also as TensorBoard events
    upd = _rows(out / "updates.csv")
    assert upd and all(0.0 <= float(r["hinge_active"]) <= 1.0 for r in upd)
    assert all(0.0 <= float(r["bc_weight"]) <= 1.0 for r in upd)
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    ea = EventAccumulator(str(out / "tb"))
    ea.Reload()
    tags = set(ea.Tags()["scalars"])
    assert {"updates/hinge_active", "validation/success_rate", "train/return"} <= tags
    assert len(ea.Scalars("validation/success_rate")) == len(ev)


@pytest.mark.parametrize("stage", ["planner", "flat"])
def test_planner_and_flat_smoke(tmp_path, stage):
    out = tmp_path / stage
    steps = 20 if stage == "planner" else 60
    man = train(stage, "fiveway", steps, str(out), config="smoke", progress=False,
                overrides={"demo_steps": 40 if stage == "planner" else 100, "eval_every": 1000})
    assert man["complete"] is True
    w = out / "weights" / man["file"]
    assert w.is_file() and man["sha256"] == hashlib.sha256(w.read_bytes()).hexdigest()
    rows = _rows(out / "eval.csv")
    assert [r["phase"] for r in rows] == ["bc", "final"]
    net = PolicyNet(w, expect={"stage": stage})
    assert net.act_dim == (2 if stage == "planner" else 3)
    if stage == "planner":      # the yield-zone range it was trained with, for load_sac_planner
        assert net.meta["yield_range"] == 50.0
    assert "command" not in json.loads(w.with_suffix(".json").read_text())     # none given: none claimed


def test_the_cli_writes_its_command_line_into_the_manifests(tmp_path, capsys):
    from stgat_hrl_ros.cli.main import main

    out = tmp_path / "p"
    argv = ["train", "--stage", "planner", "--scenario", "fiveway", "--steps", "10", "--out", str(out),
            "--config", "smoke", "--no-progress"]
    assert main(argv) == 0
    for f in ("hrl_planner_none_fiveway.json", "hrl_planner_none_fiveway.last.json"):
        man = json.loads((out / "weights" / f).read_text())
        assert man["command"] == "stgat-hrl " + " ".join(argv), f
