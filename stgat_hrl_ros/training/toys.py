"""Toy tasks that check the learners (behind `stgat-hrl bench sac-pendulum | wcsac-toy | sac`):
the constrained PointHazardEnv, the textbook single-env off-policy loop for gymnasium envs
(uniform-random warm-up, one update per step; the hierarchical policies train in training.loop,
which adds demonstrations and behaviour cloning and shares its transition step, store_step), and
the learner-speed comparison with stable-baselines3.
"""
from __future__ import annotations

import statistics
import time
from dataclasses import asdict, dataclass, field
from typing import Callable, Dict, List, Optional, Sequence

import gymnasium as gym
import numpy as np
import torch

from ..core.rl.replay import ReplayBuffer
from ..core.rl.sac import SAC, SACConfig, to_env_action
from ..core.rl.wcsac import WCSAC, WCSACConfig
from .loop import store_step


# ---- a small constrained task -------------------------------------------------------------------
class PointHazardEnv(gym.Env):
    """A point on a ring track x ∈ [0, 1) that earns reward for speed and pays cost for speed
    inside a hazard arc.

    action a ∈ [-1, 1] → speed v = (a + 1) / 2 ∈ [0, 1];  x ← (x + v·dx) mod 1
    reward r = v  (progress);  cost c = v² if x (before the move) lies in the hazard arc, else 0
    obs = [cos 2πx, sin 2πx];  episodes are `episode_len` steps (truncation, never termination).

    At full speed an episode covers 5 laps and costs 20 (4 hazard steps/lap at v=1); slowing to
    v in the hazard costs 4v per lap, so a budget of a few units forces slowing down there only.
    """

    metadata = {"render_modes": []}

    def __init__(self, episode_len: int = 100, dx: float = 0.05, hazard: tuple = (0.4, 0.6)) -> None:
        self.episode_len, self.dx, self.hazard = int(episode_len), float(dx), tuple(hazard)
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.x, self.t = 0.0, 0

    def _obs(self) -> np.ndarray:
        return np.array([np.cos(2 * np.pi * self.x), np.sin(2 * np.pi * self.x)], np.float32)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        self.x, self.t = float(self.np_random.uniform(0.0, 1.0)), 0
        return self._obs(), {}

    def step(self, action):
        v = 0.5 * (float(np.clip(np.asarray(action).reshape(-1)[0], -1.0, 1.0)) + 1.0)
        in_hazard = self.hazard[0] <= self.x < self.hazard[1]
        cost = v * v if in_hazard else 0.0
        self.x = (self.x + v * self.dx) % 1.0
        self.t += 1
        return self._obs(), v, False, self.t >= self.episode_len, {"cost": cost}


# ---- the off-policy loop ------------------------------------------------------------------------
@dataclass
class RunResult:
    steps: int
    wall_s: float
    train_returns: List[float] = field(default_factory=list)
    train_costs: List[float] = field(default_factory=list)
    evals: List[Dict[str, float]] = field(default_factory=list)  # {"step", "return", "cost"}
    last_losses: Dict[str, float] = field(default_factory=dict)


def evaluate(agent: SAC, make_env: Callable[[], gym.Env], episodes: int, seed: int) -> Dict[str, float]:
    """Mean return and cost of the deterministic policy over `episodes` seeded episodes."""
    env = make_env()
    low, high = env.action_space.low, env.action_space.high
    returns, costs = [], []
    for ep in range(episodes):
        obs, _ = env.reset(seed=seed + ep)
        ret = cost = 0.0
        done = False
        while not done:
            obs, r, term, trunc, info = env.step(to_env_action(agent.act(obs, deterministic=True), low, high))
            ret += float(r)
            cost += float(info.get("cost", 0.0))
            done = term or trunc
        returns.append(ret)
        costs.append(cost)
    env.close()
    return {"return": float(np.mean(returns)), "return_std": float(np.std(returns)), "cost": float(np.mean(costs))}


def train_off_policy(agent: SAC, make_env: Callable[[], gym.Env], steps: int, seed: int = 0,
                     eval_every: int = 0, eval_episodes: int = 10, eval_seed: int = 10_000,
                     progress: bool = False, desc: str = "train") -> RunResult:
    """Standard single-env off-policy loop: uniform-random warm-up for `learning_starts` steps,
    then one gradient update per env step. `info["cost"]` (if any) is stored as the safety cost.
    A transition is stepped and stored as in training.loop (store_step); what that loop adds is
    the demonstration / behaviour-cloning phases and the stage envs, not another update rule."""
    cfg = agent.config
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    env = make_env()
    env.action_space.seed(seed)
    low, high = env.action_space.low, env.action_space.high
    buffer = ReplayBuffer(agent.obs_dim, agent.act_dim, min(cfg.buffer_size, steps), seed=seed)
    result = RunResult(steps=steps, wall_s=0.0)
    obs, _ = env.reset(seed=seed)
    ep_ret = ep_cost = 0.0
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=steps, desc=desc, mininterval=2.0)
    t0 = time.perf_counter()
    info_losses: Dict[str, torch.Tensor] = {}
    for step in range(steps):
        if step < cfg.learning_starts:
            act = rng.uniform(-1.0, 1.0, agent.act_dim).astype(np.float32)
        else:
            act = agent.act(obs)
        next_obs, reward, cost, term, trunc, info = store_step(env, buffer, obs, act, to_env_action(act, low, high))
        ep_ret += float(reward)
        ep_cost += cost
        obs = next_obs
        if term or trunc:
            result.train_returns.append(ep_ret)
            result.train_costs.append(ep_cost)
            if bar is not None:
                bar.set_postfix(ret=f"{ep_ret:.1f}", cost=f"{ep_cost:.2f}")
            obs, _ = env.reset()
            ep_ret = ep_cost = 0.0
        if step >= cfg.learning_starts:
            info_losses = agent.update(buffer.sample(cfg.batch_size, agent.device))
        if eval_every and (step + 1) % eval_every == 0:
            ev = evaluate(agent, make_env, eval_episodes, eval_seed)
            result.evals.append({"step": step + 1, **ev})
            msg = f"[{desc}] step {step + 1}: eval return {ev['return']:.1f} cost {ev['cost']:.2f}"
            if bar is not None:
                bar.write(msg)
            else:
                print(msg, flush=True)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    env.close()
    result.wall_s = time.perf_counter() - t0
    result.last_losses = {k: float(v) for k, v in info_losses.items()}
    return result


# ---- SAC on Pendulum-v1 -----------------------------------------------------------------------------
def pendulum_config(**overrides) -> SACConfig:
    """SAC on Pendulum-v1: the CleanRL defaults (`overrides` on top)."""
    return SACConfig(**overrides)


def sac_pendulum(steps: int, seed: int = 0, learning_starts: int = 5000, eval_every: int = 2000,
                 eval_episodes: int = 20, progress: bool = True) -> Dict[str, object]:
    """SAC on Pendulum-v1 for `steps` env steps; passed = final eval return >= -200."""
    torch.set_num_threads(1)
    cfg = pendulum_config(learning_starts=learning_starts)
    agent = SAC(3, 1, cfg)
    make_env = lambda: gym.make("Pendulum-v1")  # noqa: E731
    res = train_off_policy(agent, make_env, steps, seed=seed, eval_every=eval_every, eval_episodes=10,
                           progress=progress, desc="sac-pendulum")
    final = evaluate(agent, make_env, eval_episodes, seed=10_000)
    return {
        "bench": "sac-pendulum", "env": "Pendulum-v1", "steps": steps, "seed": seed,
        "final_eval_return": final["return"], "final_eval_return_std": final["return_std"],
        "eval_episodes": eval_episodes, "target": -200.0, "passed": final["return"] >= -200.0,
        "wall_s": res.wall_s, "evals": res.evals, "last10_train_return": float(np.mean(res.train_returns[-10:])),
        "config": asdict(cfg), "torch_threads": torch.get_num_threads(),
    }


# ---- WCSAC on the constrained toy ------------------------------------------------------------------
TOY_EPISODE_LEN = 100
TOY_COST_LIM = 5.0


def toy_config(algo: str, **overrides) -> SACConfig:
    """Small, fast settings for PointHazardEnv ('sac' | 'hinge' | 'cvar')."""
    base = dict(hidden=(64, 64), batch_size=128, gamma=0.95, learning_starts=1000, policy_lr=1e-3)
    base.update(overrides)
    if algo == "sac":
        return SACConfig(**base)
    return WCSACConfig(safety_form=algo, cost_lim=TOY_COST_LIM, episode_len=TOY_EPISODE_LEN, **base)


def run_toy(algo: str, steps: int, seed: int, progress: bool = False, eval_every: int = 0) -> Dict[str, object]:
    """Train `algo` (sac | hinge | cvar) on PointHazardEnv for `steps` and evaluate it on 20 seeds."""
    cfg = toy_config(algo)
    agent = (SAC if algo == "sac" else WCSAC)(2, 1, cfg)
    make_env = lambda: PointHazardEnv(TOY_EPISODE_LEN)  # noqa: E731
    res = train_off_policy(agent, make_env, steps, seed=seed, eval_every=eval_every, eval_episodes=10,
                           progress=progress, desc=f"toy-{algo}-s{seed}")
    ev = evaluate(agent, make_env, 20, seed=10_000)
    return {"algo": algo, "seed": seed, "steps": steps, "eval_return": ev["return"], "eval_cost": ev["cost"],
            "cost_lim": TOY_COST_LIM, "below_limit": ev["cost"] <= TOY_COST_LIM,
            "train_cost_last10": float(np.mean(res.train_costs[-10:])), "wall_s": res.wall_s,
            "d": getattr(agent, "d", None), "kappa": getattr(agent, "kappa", None), "evals": res.evals,
            "last_losses": res.last_losses}


def wcsac_toy(algos: Sequence[str], steps: int, seeds: int, eval_every: int = 0, progress: bool = True,
              on_run: Optional[Callable[[Dict], None]] = None) -> Dict[str, object]:
    """run_toy for every algo x seed (on_run(result) after each), with the per-algo summary."""
    torch.set_num_threads(1)
    runs = []
    for algo in algos:
        for seed in range(seeds):
            r = run_toy(algo, steps, seed, progress=progress, eval_every=eval_every)
            runs.append(r)
            if on_run is not None:
                on_run(r)
    summary = {}
    for algo in algos:
        rs = [r for r in runs if r["algo"] == algo]
        summary[algo] = {"eval_cost_mean": float(np.mean([r["eval_cost"] for r in rs])),
                         "eval_return_mean": float(np.mean([r["eval_return"] for r in rs])),
                         "runs_below_limit": sum(r["below_limit"] for r in rs), "runs": len(rs)}
    return {"bench": "wcsac-toy", "env": "PointHazardEnv", "episode_len": TOY_EPISODE_LEN, "cost_lim": TOY_COST_LIM,
            "steps": steps, "summary": summary, "runs": runs}


# ---- learner speed vs stable-baselines3 -----------------------------------------------------------
def _fill(rng: np.random.Generator, n: int, obs_dim: int, act_dim: int):
    return (rng.normal(size=(n, obs_dim)).astype(np.float32), rng.uniform(-1, 1, (n, act_dim)).astype(np.float32),
            rng.normal(size=n).astype(np.float32), rng.normal(size=(n, obs_dim)).astype(np.float32),
            (rng.uniform(size=n) < 0.01).astype(np.float32))


def sac_speed(updates: int = 200, rounds: int = 5, buffer: int = 50_000) -> Dict[str, object]:
    """Gradient updates/s of our SAC vs SB3's SAC: same [256,256] nets, batch 256, Pendulum dims,
    pre-filled buffers, in one process; timed rounds alternate so load drifts hit both.
    Raises ImportError without stable-baselines3."""
    torch.set_num_threads(1)
    import stable_baselines3
    from stable_baselines3 import SAC as SB3SAC
    from stable_baselines3.common.logger import configure

    obs_dim, act_dim, hidden, batch = 3, 1, (256, 256), 256
    data = _fill(np.random.default_rng(0), buffer, obs_dim, act_dim)

    ours = SAC(obs_dim, act_dim, SACConfig(hidden=hidden, batch_size=batch))
    buf = ReplayBuffer(obs_dim, act_dim, buffer, seed=0)
    o, a, r, o2, d = data
    buf.add(o, a, r, np.zeros_like(r), o2, d)

    sb3 = SB3SAC("MlpPolicy", gym.make("Pendulum-v1"), batch_size=batch, learning_starts=0, buffer_size=buffer,
                 policy_kwargs=dict(net_arch=list(hidden)), device="cpu", seed=0, verbose=0)
    sb3.set_logger(configure(None, []))
    rb = sb3.replay_buffer  # fill its arrays directly: (n, n_envs=1, dim)
    rb.observations[:, 0] = o
    rb.next_observations[:, 0] = o2
    rb.actions[:, 0] = a
    rb.rewards[:, 0] = r
    rb.dones[:, 0] = d
    rb.full, rb.pos = True, 0
    torch.set_num_threads(1)  # SB3 may reset threads on construction

    def run_ours(n: int) -> float:
        t = time.perf_counter()
        for _ in range(n):
            ours.update(buf.sample(batch))
        return n / (time.perf_counter() - t)

    def run_sb3(n: int) -> float:
        t = time.perf_counter()
        sb3.train(gradient_steps=n, batch_size=batch)
        return n / (time.perf_counter() - t)

    run_ours(20), run_sb3(20)  # warm-up
    ours_rates, sb3_rates = [], []
    for _ in range(rounds):
        ours_rates.append(run_ours(updates))
        sb3_rates.append(run_sb3(updates))
    ours_med, sb3_med = statistics.median(ours_rates), statistics.median(sb3_rates)
    ratio = ours_med / sb3_med
    return {"bench": "sac-speed", "obs_dim": obs_dim, "act_dim": act_dim, "hidden": list(hidden),
            "batch_size": batch, "updates_per_round": updates, "rounds": rounds, "ours_updates_per_s": ours_med,
            "sb3_updates_per_s": sb3_med, "ratio": ratio, "ours_rounds": ours_rates, "sb3_rounds": sb3_rates,
            "torch": torch.__version__, "sb3": stable_baselines3.__version__,
            "torch_threads": torch.get_num_threads(), "target_ratio": 1.0, "passed": ratio >= 1.0}
