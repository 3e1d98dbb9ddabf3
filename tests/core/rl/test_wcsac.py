"""WCSAC: the safety-critic equations, gradients into the safety critic, the multiplier κ, the hinge
of eq. 10 and checkpoints (the constrained toy task: tests/training/test_toys.py)."""
import math

import numpy as np
import pytest
import torch

from stgat_hrl_ros.core.rl.replay import ReplayBuffer
from stgat_hrl_ros.core.rl.sac import SAC, CheckpointError, load_checkpoint
from stgat_hrl_ros.core.rl.wcsac import (
    WCSAC,
    WCSACConfig,
    cost_limit_d,
    cvar_alpha,
    cvar_coefficient,
    gaussian_safety_targets,
    wasserstein_vc_loss,
)

torch.set_num_threads(1)


def _buffer(cost_value=None, n=1000, seed=0):
    rng = np.random.default_rng(seed)
    buf = ReplayBuffer(3, 1, n, seed=seed)
    cost = np.full(n, cost_value) if cost_value is not None else rng.uniform(size=n)
    buf.add(rng.normal(size=(n, 3)), rng.uniform(-1, 1, (n, 1)), rng.normal(size=n), cost,
            rng.normal(size=(n, 3)), rng.uniform(size=n) < 0.05)
    return buf


def _cfg(form, **kw):
    base = dict(hidden=(32, 32), batch_size=64, safety_form=form, d=1.0)
    base.update(kw)
    return WCSACConfig(**base)


# ---- equations ---------------------------------------------------------------------------------------
def test_cost_limit_d_formula():
    # d = cost_lim (1-γ^T) / ((1-γ) T)
    assert cost_limit_d(25.0, 1000, 0.99) == pytest.approx(25.0 * (1 - 0.99 ** 1000) / (0.01 * 1000))
    assert cost_limit_d(5.0, 100, 0.95) == pytest.approx(0.99408, abs=1e-5)
    assert WCSACConfig(cost_lim=5.0, episode_len=100, gamma=0.95).limit == pytest.approx(cost_limit_d(5.0, 100, 0.95))
    assert WCSACConfig(d=0.3).limit == 0.3


def test_cvar_coefficient_and_cvar():
    assert cvar_coefficient(1.0) == 0.0
    assert cvar_coefficient(0.5) == pytest.approx(math.sqrt(2 / math.pi), rel=1e-9)  # φ(0)/0.5
    assert cvar_coefficient(0.1) == pytest.approx(1.75498, abs=1e-4)
    with pytest.raises(ValueError):
        cvar_coefficient(0.0)
    out = cvar_alpha(torch.tensor([1.0, 2.0]), torch.tensor([4.0, 0.25]), 0.5)
    torch.testing.assert_close(out, torch.tensor([2.0, 2.25]))


def test_gaussian_safety_targets_and_done_mask():
    c = torch.tensor([1.0, 1.0, 0.5])
    done = torch.tensor([0.0, 1.0, 0.0])
    qc = torch.tensor([2.0, 2.0, 0.1])
    qc_next, vc_next = torch.tensor([3.0, 3.0, 0.0]), torch.tensor([0.5, 0.5, 0.0])
    g = 0.9
    qc_hat, vc_hat = gaussian_safety_targets(c, done, g, qc, qc_next, vc_next, eps=1e-8)
    torch.testing.assert_close(qc_hat, torch.tensor([1 + g * 3, 1.0, 0.5]))
    v0 = 1 + 2 * g * 1 * 3 + g * g * 0.5 + g * g * 9 - 4   # c² + 2γcQc' + γ²Vc' + γ²Qc'² - Qc²
    v2 = 0.25 - 0.01
    torch.testing.assert_close(vc_hat, torch.tensor([v0, 1e-8, v2]))  # done: c² - Qc² = -3 -> clamped to ε


def test_wasserstein_vc_loss_zero_iff_equal():
    v = torch.tensor([0.5, 2.0])
    assert float(wasserstein_vc_loss(v, v)) == pytest.approx(0.0, abs=1e-7)
    # (sqrt(a) - sqrt(b))^2
    assert float(wasserstein_vc_loss(torch.tensor([4.0]), torch.tensor([1.0]))) == pytest.approx(1.0)


def test_bad_safety_form_refused():
    with pytest.raises(ValueError, match="safety_form"):
        WCSACConfig(safety_form="lagrange")


# ---- gradients ------------------------------------------------------------------------------------------
def test_gaussian_safety_critic_receives_gradients_in_its_own_losses():
    """The PyTorch-port bug (detached Qc/Vc) would leave these gradients None/zero."""
    agent = WCSAC(3, 1, _cfg("cvar"))
    batch = _buffer().sample(64)
    with torch.no_grad():
        next_act, _, _ = agent.actor.sample(batch.next_obs)
        safe_next = agent.critic_target(batch.next_obs, next_act)[2:]
    safe = agent.critic(batch.obs, batch.act)[2:]
    loss = agent._safety_critic_loss(batch, safe, safe_next, {})
    loss.backward()
    for layer in agent.critic.layers:
        g = layer.weight.grad
        assert g is not None and g[2].abs().sum() > 0 and g[3].abs().sum() > 0  # Qc member and Vc member
        assert g[:2].abs().sum() == 0                                            # reward critics untouched
    assert all(p.grad is None for p in agent.critic_target.parameters())
    before = [p[2:].clone() for p in agent.critic.parameters()]
    agent.update(batch)
    assert all(not torch.equal(a, b[2:]) for a, b in zip(before, agent.critic.parameters()))


@pytest.mark.slow      # a training run (600 updates)
def test_safety_critic_learns_expected_cost_return():
    """Constant cost c = 1 with no terminations: Qc -> 1/(1-γ), Vc -> ~0."""
    torch.manual_seed(0)
    agent = WCSAC(3, 1, _cfg("cvar", gamma=0.5, hidden=(64, 64), q_lr=3e-3, tau=0.05))
    buf = ReplayBuffer(3, 1, 1000, seed=0)
    rng = np.random.default_rng(0)
    buf.add(rng.normal(size=(1000, 3)), rng.uniform(-1, 1, (1000, 1)), np.zeros(1000), np.ones(1000),
            rng.normal(size=(1000, 3)), np.zeros(1000))
    for _ in range(600):
        info = agent.update(buf.sample(64))
    assert float(info["qc"]) == pytest.approx(2.0, abs=0.15)
    assert float(info["vc"]) < 0.1


def test_kappa_grows_while_cvar_exceeds_limit_and_stays_nonnegative():
    hi = WCSAC(3, 1, _cfg("cvar", d=0.0, kappa_lr=0.05))
    lo = WCSAC(3, 1, _cfg("cvar", d=1e6, kappa_lr=0.05))
    buf = _buffer(cost_value=1.0)
    for _ in range(30):
        b = buf.sample(64)
        hi.update(b)
        lo.update(b)
    assert hi.kappa > 0.5
    assert lo.kappa == 0.0


def test_hinge_term_is_beta_times_excess_and_zero_below_d():
    agent = WCSAC(3, 1, _cfg("hinge", beta=7.0))
    obs = torch.randn(16, 3)
    act = torch.zeros(16, 1, requires_grad=True)
    q_min = agent.q_safe(obs, act).min(0).values.detach()
    agent.d = float(q_min.min()) - 1.0                      # every sample above d
    term = agent._actor_safety_term(agent.q_safe(obs, act), {})
    torch.testing.assert_close(term, 7.0 * (q_min - agent.d).mean())
    agent.d = float(q_min.max()) + 1.0                      # every sample below d: no penalty, no gradient
    term = agent._actor_safety_term(agent.q_safe(obs, act), {})
    assert float(term.detach()) == 0.0
    term.backward()
    assert act.grad is None or float(act.grad.abs().sum()) == 0.0


def test_wcsac_checkpoint_roundtrip_and_form_mismatch(tmp_path):
    agent = WCSAC(3, 1, _cfg("cvar", kappa_init=0.7))
    buf = _buffer()
    for _ in range(3):
        agent.update(buf.sample(64))
    path = tmp_path / "wcsac.pt"
    agent.save(path)
    clone = WCSAC.load(path)
    assert clone.kappa == pytest.approx(agent.kappa) and clone.d == agent.d
    obs = np.zeros((2, 3), np.float32)
    np.testing.assert_array_equal(agent.act(obs, deterministic=True), clone.act(obs, deterministic=True))
    with pytest.raises(CheckpointError, match="safety_form"):
        WCSAC(3, 1, _cfg("hinge")).load_state_dict(load_checkpoint(path))
    with pytest.raises(CheckpointError, match="WCSAC"):
        SAC.load(path)


def test_safety_target_aggregation():
    from stgat_hrl_ros.core.rl.wcsac import aggregate_safety_target

    t = torch.tensor([[0.1, 0.5], [0.3, 0.2]])
    assert aggregate_safety_target(t, "max").tolist() == pytest.approx([0.3, 0.5])
    assert aggregate_safety_target(t, "mean").tolist() == pytest.approx([0.2, 0.35])
    assert aggregate_safety_target(t, "min").tolist() == pytest.approx([0.1, 0.2])
    with pytest.raises(ValueError, match="safety_target"):
        _cfg("hinge", safety_target="median")


@pytest.mark.slow      # a training run (1,500 updates)
def test_hinge_safety_critic_reaches_the_discounted_cost_of_a_sparse_cost():
    """A sparse cost (1 on 10 % of the transitions, none terminal), gamma 0.8: the expected
    discounted cost is 0.1 / (1 - 0.8) = 0.5 everywhere. The pessimistic target gets there; the
    twin-critic min settles below it (the optimism that kept the controller's hinge idle)."""
    def fit(how):
        torch.manual_seed(0)
        agent = WCSAC(3, 1, _cfg("hinge", gamma=0.8, hidden=(64, 64), q_lr=3e-3, tau=0.05, safety_target=how))
        rng = np.random.default_rng(0)
        buf = ReplayBuffer(3, 1, 2000, seed=0)
        buf.add(rng.normal(size=(2000, 3)), rng.uniform(-1, 1, (2000, 1)), np.zeros(2000),
                (rng.uniform(size=2000) < 0.1).astype(float), rng.normal(size=(2000, 3)), np.zeros(2000))
        for _ in range(1500):
            agent.update(buf.sample(128))
        with torch.no_grad():
            return float(agent.critic(torch.from_numpy(buf.obs), torch.from_numpy(buf.act))[2:].min(0).values.mean())

    q_max, q_min = fit("max"), fit("min")
    assert q_max == pytest.approx(0.5, abs=0.1)
    assert q_min < q_max - 0.05
