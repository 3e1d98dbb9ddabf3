"""training.toys: the off-policy loop learns Pendulum, and on the constrained toy task SAC
violates the cost limit while both WCSAC forms keep it."""
import gymnasium as gym
import numpy as np
import pytest
import torch

from stgat_hrl_ros.core.rl.sac import SAC, SACConfig
from stgat_hrl_ros.training.toys import TOY_COST_LIM, PointHazardEnv, evaluate, run_toy, train_off_policy

torch.set_num_threads(1)


@pytest.mark.slow      # a training run
def test_sac_learns_pendulum_quickly():
    """CI-sized check (small nets, 4k steps): from random (~ -1200 .. -1600) to swinging up.

    The return after 4k steps is one training run's, and a training run is chaotic: it differs by
    a few hundred between seeds and between CPUs (torch's float results differ; one seed gave
    -620 on one x86-64 path and -332 on another, six seeds -225 .. -620 on one). So the bar is
    "clearly learned" (> -800, and 500 better than the untrained actor), not one run's number.
    torch is seeded before the actor is built, so the result does not depend on the tests run
    before this one."""
    torch.manual_seed(0)
    agent = SAC(3, 1, SACConfig(hidden=(64, 64), batch_size=128, learning_starts=1000))
    make_env = lambda: gym.make("Pendulum-v1")  # noqa: E731
    before = evaluate(agent, make_env, 5, seed=123)["return"]
    train_off_policy(agent, make_env, 4000, seed=0)
    after = evaluate(agent, make_env, 5, seed=123)["return"]
    assert before < -900
    assert after > -800 and after > before + 500, f"return {before:.0f} before, {after:.0f} after 4k steps"


# ---- the constrained toy task ------------------------------------------------------------------------------
def test_toy_env_cost_and_reward():
    env = PointHazardEnv(100)
    env.reset(seed=0)
    total_r = total_c = 0.0
    for _ in range(100):
        _, r, term, trunc, info = env.step(np.array([1.0]))
        total_r += r
        total_c += info["cost"]
        assert not term
    assert trunc and total_r == pytest.approx(100.0) and total_c == pytest.approx(20.0, abs=1.0)


@pytest.mark.slow      # training runs
@pytest.mark.parametrize("algo,steps", [("sac", 3000), ("hinge", 8000), ("cvar", 8000)])
def test_toy_constraint(algo, steps):
    """Plain SAC races through the hazard (cost ≈ 17 > 5); both WCSAC forms hold the cost at the
    limit. A constrained learner settles at its limit, and where one training run lands is chaotic:
    the cvar form's cost was 4.20 .. 4.61 over three seeds on one x86-64 numeric path and 4.60 ..
    4.98 for one seed over three paths (torch's float results differ between CPUs), so "at the
    limit" allows 30 % -- still far below plain SAC's. torch is seeded before the agent is built,
    so the result does not depend on the tests run before this one."""
    torch.manual_seed(0)
    r = run_toy(algo, steps, seed=0)
    if algo == "sac":
        assert r["eval_cost"] > 2 * TOY_COST_LIM and r["eval_return"] > 90
    else:
        assert r["eval_cost"] <= 1.3 * TOY_COST_LIM, r
        assert r["eval_return"] > 50, r  # still drives: slows in the hazard only
