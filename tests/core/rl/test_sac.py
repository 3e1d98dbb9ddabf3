"""SAC + replay buffer: math of the policy, target updates, checkpoints (learning Pendulum:
tests/training/test_toys.py)."""
import os

import numpy as np
import pytest
import torch

from stgat_hrl_ros.core.rl.replay import Batch, ReplayBuffer
from stgat_hrl_ros.core.rl.sac import (
    LOG_STD_MAX,
    LOG_STD_MIN,
    SAC,
    CheckpointError,
    SACConfig,
    from_env_action,
    load_checkpoint,
    to_env_action,
)

torch.set_num_threads(1)


def _filled_buffer(n=2000, obs_dim=3, act_dim=1, seed=0, capacity=None):
    rng = np.random.default_rng(seed)
    buf = ReplayBuffer(obs_dim, act_dim, capacity or n, seed=seed)
    rows = (rng.normal(size=(n, obs_dim)), rng.uniform(-1, 1, (n, act_dim)), rng.normal(size=n),
            rng.uniform(size=n), rng.normal(size=(n, obs_dim)), (rng.uniform(size=n) < 0.05))
    for i in range(0, n, 100):
        buf.add(*(r[i:i + 100] for r in rows))
    return buf


def _small(**kw):
    return SACConfig(hidden=(32, 32), batch_size=64, **kw)


# ---- replay buffer ------------------------------------------------------------------------------------
def test_replay_ring_overwrites_oldest_and_counts():
    buf = ReplayBuffer(2, 1, capacity=5, seed=0)
    for i in range(7):
        buf.add([i, i], [0.1 * i], i, 2 * i, [i + 1, i + 1], i == 6)
    assert len(buf) == 5 and buf.pos == 2
    assert sorted(buf.reward.tolist()) == [2, 3, 4, 5, 6]
    assert buf.cost[buf.reward == 6][0] == 12 and buf.done[buf.reward == 6][0] == 1.0
    b = buf.sample(16)
    assert isinstance(b, Batch) and b.obs.shape == (16, 2) and b.act.shape == (16, 1) and b.reward.shape == (16,)
    assert b.obs.dtype == torch.float32
    # every sampled row is a consistent transition
    assert torch.equal(b.next_obs[:, 0], b.obs[:, 0] + 1) and torch.equal(b.cost, 2 * b.reward)


def test_replay_sampling_is_seeded():
    a, b = _filled_buffer(seed=3), _filled_buffer(seed=3)
    assert torch.equal(a.sample(32).obs, b.sample(32).obs)
    assert not torch.equal(a.sample(32).obs, _filled_buffer(seed=4).sample(32).obs)


def test_replay_save_load_resumes_exactly(tmp_path):
    buf = _filled_buffer(n=300, capacity=200)  # wrapped ring
    buf.sample(10)
    path = tmp_path / "rb.npz"
    buf.save(path)
    restored = ReplayBuffer.load(path)
    assert (restored.size, restored.pos, restored.capacity) == (buf.size, buf.pos, buf.capacity)
    np.testing.assert_array_equal(restored.obs, buf.obs)
    # the generator state travels too: the next samples are identical
    assert torch.equal(restored.sample(64).act, buf.sample(64).act)
    restored.add(np.zeros(3), np.zeros(1), 0.0, 0.0, np.zeros(3), False)
    buf.add(np.zeros(3), np.zeros(1), 0.0, 0.0, np.zeros(3), False)
    np.testing.assert_array_equal(restored.obs, buf.obs)


def test_replay_load_refuses_corrupt_file(tmp_path):
    path = tmp_path / "rb.npz"
    path.write_bytes(b"not an npz file at all")
    with pytest.raises(ValueError, match="corrupt"):
        ReplayBuffer.load(path)


# ---- policy math -------------------------------------------------------------------------------------
def test_tanh_gaussian_log_prob_matches_torch_distributions():
    agent = SAC(4, 3, _small())
    obs = torch.randn(256, 4)
    torch.manual_seed(1)
    a, log_pi, a_mean = agent.actor.sample(obs)
    torch.manual_seed(1)
    mean, log_std = agent.actor(obs)
    u = mean + log_std.exp() * torch.randn_like(mean)
    dist = torch.distributions.TransformedDistribution(
        torch.distributions.Normal(mean, log_std.exp()), [torch.distributions.TanhTransform()])
    torch.testing.assert_close(a, torch.tanh(u))
    torch.testing.assert_close(log_pi, dist.log_prob(torch.tanh(u).clamp(-1 + 1e-6, 1 - 1e-6)).sum(-1),
                               atol=2e-3, rtol=1e-4)
    torch.testing.assert_close(a_mean, torch.tanh(mean))


def test_log_std_is_clamped_and_actions_bounded():
    agent = SAC(2, 2, _small())
    obs = torch.randn(512, 2) * 1e4  # drives the head to saturation
    _, log_std = agent.actor(obs)
    assert log_std.min() >= LOG_STD_MIN and log_std.max() <= LOG_STD_MAX
    a = agent.act(obs.numpy())
    assert a.shape == (512, 2) and np.all(np.abs(a) <= 1.0)
    single = agent.act(np.zeros(2, np.float32), deterministic=True)
    assert single.shape == (2,)
    np.testing.assert_array_equal(single, agent.act(np.zeros(2, np.float32), deterministic=True))


def test_env_action_mapping_roundtrip():
    low, high = np.array([-2.0, 0.0]), np.array([2.0, 10.0])
    np.testing.assert_allclose(to_env_action(np.array([-1.0, 1.0]), low, high), [-2.0, 10.0])
    np.testing.assert_allclose(from_env_action(to_env_action(np.array([0.3, -0.7]), low, high), low, high), [0.3, -0.7])


def test_target_entropy_and_defaults():
    agent = SAC(3, 2)
    cfg = agent.config
    assert agent.target_entropy == -2.0
    assert (cfg.policy_lr, cfg.q_lr, cfg.batch_size, cfg.gamma, cfg.tau) == (3e-4, 1e-3, 256, 0.99, 0.005)
    assert len(agent.critic_optimizer.param_groups[0]["params"]) == 6  # both Qs, one optimizer


def test_update_moves_targets_by_tau_and_returns_tensors():
    agent = SAC(3, 1, _small(tau=0.1))
    buf = _filled_buffer()
    target_before = [p.clone() for p in agent.critic_target.parameters()]
    info = agent.update(buf.sample(64))
    for old, t, online in zip(target_before, agent.critic_target.parameters(), agent.critic.parameters()):
        torch.testing.assert_close(t, 0.9 * old + 0.1 * online)
    assert all(isinstance(v, torch.Tensor) and not v.requires_grad for v in info.values())
    assert {"q_loss", "actor_loss", "alpha_loss", "alpha", "entropy"} <= set(info)
    # actor loss gradients never leak into the critics' .grad
    assert all(p.grad is None or torch.isfinite(p.grad).all() for p in agent.critic.parameters())


@pytest.mark.slow      # a training run (800 updates)
def test_critics_regress_one_step_reward():
    """γ = 0: Q_j(s, a) must converge to r(s, a) = -(a - s)^2."""
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    n = 4000
    s, a = rng.uniform(-1, 1, (n, 1)), rng.uniform(-1, 1, (n, 1))
    buf = ReplayBuffer(1, 1, n, seed=0)
    buf.add(s, a, -((a - s) ** 2)[:, 0], np.zeros(n), s, np.zeros(n))
    agent = SAC(1, 1, SACConfig(hidden=(64, 64), batch_size=128, gamma=0.0))
    for _ in range(800):
        agent.update(buf.sample(128))
    test_s, test_a = torch.tensor([[0.5], [-0.5], [0.0]]), torch.tensor([[0.5], [0.5], [-1.0]])
    q = agent.q_reward(test_s, test_a).detach()
    torch.testing.assert_close(q, torch.tensor([0.0, -1.0, -1.0]).expand(2, 3), atol=0.12, rtol=0)


# ---- checkpoints --------------------------------------------------------------------------------------
def test_checkpoint_roundtrip_resumes_identically(tmp_path):
    buf = _filled_buffer()
    agent = SAC(3, 1, _small())
    for _ in range(5):
        agent.update(buf.sample(64))
    path = tmp_path / "sac.pt"
    agent.save(path)
    clone = SAC.load(path)
    obs = np.random.default_rng(0).normal(size=(8, 3)).astype(np.float32)
    np.testing.assert_array_equal(agent.act(obs, deterministic=True), clone.act(obs, deterministic=True))
    assert clone.alpha == pytest.approx(agent.alpha)
    batch = buf.sample(64)
    torch.manual_seed(7)
    a = agent.update(batch)
    torch.manual_seed(7)
    b = clone.update(batch)
    for k in a:
        torch.testing.assert_close(a[k], b[k])  # optimizer moments restored too


def test_checkpoint_refuses_corrupt_truncated_and_mismatched(tmp_path):
    agent = SAC(3, 1, _small())
    good = tmp_path / "good.pt"
    agent.save(good)
    truncated = tmp_path / "trunc.pt"
    truncated.write_bytes(good.read_bytes()[: os.path.getsize(good) // 2])
    with pytest.raises(CheckpointError, match="corrupt"):
        SAC.load(truncated)
    with pytest.raises(CheckpointError, match="does not exist"):
        SAC.load(tmp_path / "missing.pt")
    # a pickle of an arbitrary object is refused by weights_only loading
    evil = tmp_path / "evil.pt"
    torch.save({"obj": _Arbitrary()}, evil)
    with pytest.raises(CheckpointError):
        load_checkpoint(evil)
    with pytest.raises(CheckpointError, match="dims"):
        SAC(4, 1, _small()).load_state_dict(load_checkpoint(good))
    with pytest.raises(CheckpointError, match="hidden"):
        SAC(3, 1, SACConfig(hidden=(16, 16))).load_state_dict(load_checkpoint(good))


class _Arbitrary:
    pass


# ---- learning -----------------------------------------------------------------------------------------
def test_bench_subcommands_registered_and_speed_bench_writes_json(tmp_path):
    pytest.importorskip("stable_baselines3")
    import json

    from stgat_hrl_ros.cli.main import build_parser, main

    parser = build_parser()
    funcs = {target: parser.parse_args(["bench", target]).func for target in ("sac", "sac-pendulum", "wcsac-toy")}
    assert len(set(funcs.values())) == 3, funcs       # three benchmarks, not one handler registered thrice
    out = tmp_path / "speed.json"
    main(["bench", "sac", "--updates", "5", "--rounds", "1", "--buffer", "1000", "--json", str(out)])
    d = json.loads(out.read_text())
    assert d["hidden"] == [256, 256] and d["batch_size"] == 256
    assert d["ours_updates_per_s"] > 0 and d["sb3_updates_per_s"] > 0
    assert d["ratio"] == pytest.approx(d["ours_updates_per_s"] / d["sb3_updates_per_s"])
