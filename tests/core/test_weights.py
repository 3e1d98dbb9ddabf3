"""core.weights: the one weights format and its one loader -- every kind round-trips, the manifest's
sha256 is checked, foreign / unsafe / other-kind files are refused, and the files written before
the format (the shipped weights) load through the same loader."""
import hashlib
import io
import json
import pickle

import numpy as np
import pytest
import torch

from stgat_hrl_ros.config import WEIGHTS_DIR
from stgat_hrl_ros.core.prediction.stgat import STGAT, STGATConfig, load_weights, save_weights
from stgat_hrl_ros.core.rl.sac import SAC, Actor, CheckpointError, SACConfig, load_checkpoint
from stgat_hrl_ros.core.weights import (
    KINDS,
    LEGACY_POLICY_FORMAT,
    LEGACY_STGAT_FORMAT,
    WEIGHTS_FORMAT,
    PolicyNet,
    WeightsError,
    read_weights,
    save_policy,
    write_manifest,
    write_weights,
)

torch.set_num_threads(1)


def test_every_kind_round_trips_weights_only(tmp_path):
    sd = {"w": torch.arange(6.0).view(2, 3), "b": torch.zeros(2)}
    for kind in KINDS:
        p = tmp_path / f"{kind}.pt"
        sha = write_weights(p, kind, {"net": sd}, {"n": 2, "name": "x"}, {"stage": "planner"})
        assert sha == hashlib.sha256(p.read_bytes()).hexdigest()
        blob = torch.load(p, weights_only=True)          # plain torch, no code in the file
        assert blob["format"] == WEIGHTS_FORMAT and blob["kind"] == kind
        wf = read_weights(p, kind)
        assert (wf.kind, wf.sha256, wf.config, wf.meta) == (kind, sha, {"n": 2, "name": "x"}, {"stage": "planner"})
        torch.testing.assert_close(wf.state["net"]["w"], sd["w"])
        others = [k for k in KINDS if k != kind]
        with pytest.raises(WeightsError, match=f"kind {kind!r}"):
            read_weights(p, others[0])


def test_manifest_is_written_beside_and_checked(tmp_path):
    p = tmp_path / "a.pt"
    sha = write_weights(p, "policy", {"actor": {"x": torch.ones(1)}}, {"obs_dim": 1})
    man = write_manifest(p, sha, "policy", config={"lr": 1e-3}, seeds=[0, 9], metrics={"success_rate": 1.0})
    on_disk = json.loads((tmp_path / "a.json").read_text())
    assert on_disk == man and man["file"] == "a.pt" and man["sha256"] == sha and man["kind"] == "policy"
    assert man["format"] == WEIGHTS_FORMAT and man["seeds"] == [0, 9]
    assert read_weights(p, "policy").manifest == man
    (tmp_path / "a.json").write_text(json.dumps({**man, "sha256": "0" * 64}))
    with pytest.raises(WeightsError, match="sha256"):
        read_weights(p, "policy")
    assert read_weights(p, "policy", check_manifest=False).sha256 == sha
    (tmp_path / "a.json").unlink()
    read_weights(p, "policy")                               # no manifest: nothing to check against
    with pytest.raises(WeightsError, match="manifest for a.pt not found"):
        read_weights(p, "policy", require_manifest=True)


def test_expect_checks_the_meta(tmp_path):
    p = tmp_path / "a.pt"
    write_weights(p, "policy", {"actor": {}}, {}, {"stage": "planner", "context": "stgat"})
    read_weights(p, "policy", expect={"stage": "planner"})
    with pytest.raises(WeightsError, match="stage is 'planner', expected 'controller'"):
        read_weights(p, "policy", expect={"stage": "controller"})


def test_missing_corrupt_foreign_and_unsafe_files_are_refused(tmp_path):
    with pytest.raises(WeightsError, match="not found"):
        read_weights(tmp_path / "missing.pt", "stgat")
    p = tmp_path / "x.pt"
    p.write_bytes(b"not a torch file")
    with pytest.raises(WeightsError, match="not a loadable"):
        read_weights(p, "stgat")
    torch.save({"weight": torch.zeros(3)}, p)
    with pytest.raises(WeightsError, match="not an ST-GAT weights file"):
        read_weights(p, "stgat")

    class Evil:
        def __reduce__(self):
            return (print, ("pwned",))

    buf = io.BytesIO()
    torch.save({"format": WEIGHTS_FORMAT, "kind": "stgat", "x": Evil()}, buf, pickle_module=pickle)
    p.write_bytes(buf.getvalue())
    with pytest.raises(WeightsError, match="not a loadable"):
        read_weights(p, "stgat")


def test_policy_stgat_and_checkpoint_files_use_the_one_format(tmp_path):
    torch.manual_seed(0)
    actor = Actor(5, 2, (8,))
    save_policy(tmp_path / "p.pt", actor.state_dict(), 5, 2, (8,), {"stage": "flat"})
    save_weights(STGAT(STGATConfig()), tmp_path / "s.pt")
    SAC(3, 1, SACConfig(hidden=(8, 8), batch_size=8)).save(tmp_path / "c.pt")
    for name, kind in (("p", "policy"), ("s", "stgat"), ("c", "sac-checkpoint")):
        blob = torch.load(tmp_path / f"{name}.pt", weights_only=True)
        assert (blob["format"], blob["kind"]) == (WEIGHTS_FORMAT, kind)
    net = PolicyNet(tmp_path / "p.pt", expect={"stage": "flat"})
    obs = np.linspace(-1, 1, 5)
    with torch.no_grad():
        want = torch.tanh(actor(torch.as_tensor(obs, dtype=torch.float32)[None])[0])[0].numpy()
    np.testing.assert_allclose(net(obs), want, rtol=0, atol=0)
    # an inference loader never takes a checkpoint, nor a checkpoint loader a policy
    with pytest.raises(WeightsError, match="kind 'sac-checkpoint'"):
        PolicyNet(tmp_path / "c.pt")
    with pytest.raises(CheckpointError, match="kind 'policy'"):
        load_checkpoint(tmp_path / "p.pt")
    with pytest.raises(WeightsError, match="not an ST-GAT"):
        load_weights(tmp_path / "p.pt", check_manifest=False)


def _legacy_policy(path, actor, meta):
    blob = {"format": LEGACY_POLICY_FORMAT, "obs_dim": 5, "act_dim": 2, "hidden": [8],
            "actor": actor.state_dict(), "meta": json.dumps(meta, sort_keys=True)}
    torch.save(blob, path)


def test_files_written_before_the_format_load_through_the_one_loader(tmp_path):
    torch.manual_seed(1)
    actor = Actor(5, 2, (8,))
    _legacy_policy(tmp_path / "p.pt", actor, {"stage": "planner"})
    net = PolicyNet(tmp_path / "p.pt", expect={"stage": "planner"})
    for k, v in actor.state_dict().items():
        torch.testing.assert_close(net.actor.state_dict()[k], v, rtol=0, atol=0)
    m = STGAT(STGATConfig())
    torch.save({"format": LEGACY_STGAT_FORMAT, "config": __import__("dataclasses").asdict(m.cfg),
                "state_dict": m.state_dict(), "extra": "{}"}, tmp_path / "s.pt")
    got = load_weights(tmp_path / "s.pt", check_manifest=False)
    for k, v in m.state_dict().items():
        torch.testing.assert_close(got.state_dict()[k], v, rtol=0, atol=0)
    agent = SAC(3, 1, SACConfig(hidden=(8, 8), batch_size=8))
    torch.save(agent.state_dict(), tmp_path / "c.pt")      # the checkpoints SAC.save wrote before
    clone = SAC.load(tmp_path / "c.pt")
    obs = np.zeros((2, 3), np.float32)
    np.testing.assert_array_equal(clone.act(obs, deterministic=True), agent.act(obs, deterministic=True))


@pytest.mark.parametrize("name", sorted(str(p.relative_to(WEIGHTS_DIR)) for p in WEIGHTS_DIR.rglob("*.pt")))
def test_shipped_files_load_through_the_one_loader_and_match_their_manifests(name):
    path = WEIGHTS_DIR / name
    kind = "stgat" if path.name.startswith(("stgat_", "hrl_stgat_")) else "policy"
    wf = read_weights(path, kind, require_manifest=True)
    assert wf.manifest["sha256"] == wf.sha256
    blob = torch.load(path, weights_only=True)
    if blob["format"] == WEIGHTS_FORMAT:
        want = blob["state"]["actor" if kind == "policy" else "model"]
    else:                                   # written before the format: the tensors as they are in the file
        assert blob["format"] == (LEGACY_POLICY_FORMAT if kind == "policy" else LEGACY_STGAT_FORMAT)
        want = blob["actor"] if kind == "policy" else blob["state_dict"]
    have = wf.state["actor" if kind == "policy" else "model"]
    assert set(have) == set(want)
    for k, v in want.items():
        torch.testing.assert_close(have[k], v, rtol=0, atol=0)
    if kind == "stgat":
        load_weights(path)                  # and it builds the network its config names
    else:
        PolicyNet(path)


def test_read_manifest_names_a_missing_or_broken_manifest(tmp_path):
    from stgat_hrl_ros.core.weights import read_manifest

    (tmp_path / "a.json").write_text('{"sha256": "x", "kind": "policy"}')
    assert read_manifest(tmp_path / "a.pt") == {"sha256": "x", "kind": "policy"}
    with pytest.raises(WeightsError, match="manifest for b.pt not found"):
        read_manifest(tmp_path / "b.pt")
    (tmp_path / "c.json").write_text("{")
    with pytest.raises(WeightsError, match="c.json is not valid JSON"):
        read_manifest(tmp_path / "c.pt")
