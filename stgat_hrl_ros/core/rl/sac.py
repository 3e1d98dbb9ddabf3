"""Soft Actor-Critic (Haarnoja et al. 2018), CleanRL-style, for the path planner (paper Fig. 3).

    critic:  L(Q_j)   = E[(Q_j(s,a) - y)^2],   y = r + γ(1-done)(min_j Q'_j(s',a') - α log π(a'|s'))
    actor:   L(π)     = E[α log π(a|s) - min_j Q_j(s,a)],  a ~ π(·|s) (reparameterised)
    alpha:   L(α)     = E[-α (log π(a|s) + H_target)],      H_target = -|A|
    targets: θ' ← (1-τ) θ' + τ θ

The policy acts in [-1, 1]^|A| (tanh-squashed Gaussian); map to the env's bounds with
`to_env_action`. The twin critics Q_1, Q_2 (and WCSAC's safety critics) are one ensemble network (batched
matmuls) with one optimizer, so all critics are evaluated and stepped in a single fused pass.
"""
from __future__ import annotations

import copy
import math
import os
from dataclasses import asdict, dataclass, fields
from typing import Dict, Optional, Union

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from stgat_hrl_ros.core.rl.replay import Batch
from stgat_hrl_ros.core.weights import CheckpointError, WeightsError, read_weights, write_weights

LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0


@dataclass
class SACConfig:
    """SAC hyper-parameters (CleanRL defaults)."""

    hidden: tuple = (256, 256)    # hidden layer widths, actor and critics
    policy_lr: float = 3e-4       # actor learning rate
    q_lr: float = 1e-3            # critic (and entropy temperature) learning rate
    batch_size: int = 256
    gamma: float = 0.99           # discount γ
    tau: float = 0.005            # Polyak rate τ of the target critics
    learning_starts: int = 5000   # [env steps] uniform-random warm-up before updates
    alpha: float = 0.2            # initial (or fixed, when autotune=False) entropy temperature α
    autotune: bool = True         # learn α towards target entropy -|A|
    buffer_size: int = 1_000_000

    @classmethod
    def from_dict(cls, d: dict) -> "SACConfig":
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown {cls.__name__} keys: {sorted(unknown)}")
        d = dict(d)
        if "hidden" in d:
            d["hidden"] = tuple(int(h) for h in d["hidden"])
        return cls(**d)


def to_env_action(a: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Map a policy action in [-1, 1] to the box [low, high]."""
    return low + 0.5 * (np.asarray(a) + 1.0) * (high - low)


def from_env_action(a: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Inverse of `to_env_action` (for storing env-space actions, e.g. demonstrations)."""
    return np.clip(2.0 * (np.asarray(a) - low) / (high - low) - 1.0, -1.0, 1.0)


# ---- networks ---------------------------------------------------------------------------------
class EnsembleLinear(nn.Module):
    """`n` independent linear layers evaluated with one batched matmul: (n, B, in) -> (n, B, out)."""

    def __init__(self, n: int, in_features: int, out_features: int) -> None:
        super().__init__()
        bound = 1.0 / math.sqrt(in_features)  # nn.Linear's default init, per member
        self.weight = nn.Parameter(torch.empty(n, in_features, out_features).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.empty(n, 1, out_features).uniform_(-bound, bound))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.baddbmm(self.bias, x, self.weight)


class EnsembleMLP(nn.Module):
    """`n` MLPs sharing an input: (B, in) -> (n, B) scalar outputs. Used for Q_1..n(s, a)."""

    def __init__(self, n: int, in_dim: int, hidden: tuple) -> None:
        super().__init__()
        self.n = n
        dims = (in_dim, *hidden, 1)
        self.layers = nn.ModuleList(EnsembleLinear(n, i, o) for i, o in zip(dims[:-1], dims[1:]))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = x.unsqueeze(0).expand(self.n, *x.shape)
        for layer in self.layers[:-1]:
            h = layer(h).relu_()
        return self.layers[-1](h).squeeze(-1)


class QEnsemble(EnsembleMLP):
    """Q_j(s, a), j = 1..n, one batched network."""

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:  # -> (n, B)
        return super().forward(torch.cat([obs, act], dim=-1))


class Actor(nn.Module):
    """Tanh-squashed Gaussian policy π(a|s) on [-1, 1]^|A|."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple) -> None:
        super().__init__()
        dims = (obs_dim, *hidden)
        self.trunk = nn.Sequential(*[m for i, o in zip(dims[:-1], dims[1:]) for m in (nn.Linear(i, o), nn.ReLU(inplace=True))])
        self.head = nn.Linear(dims[-1], 2 * act_dim)  # mean and log-std in one matmul

    def forward(self, obs: torch.Tensor):
        mean, log_std = self.head(self.trunk(obs)).chunk(2, dim=-1)
        # log σ squashed smoothly into [LOG_STD_MIN, LOG_STD_MAX] (CleanRL)
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (torch.tanh(log_std) + 1.0)
        return mean, log_std

    def sample(self, obs: torch.Tensor):
        """a = tanh(u), u = μ + σ ε; returns (a, log π(a|s) with the tanh correction, tanh(μ))."""
        mean, log_std = self(obs)
        eps = torch.randn_like(mean)
        u = mean + log_std.exp() * eps
        # log N(u; μ, σ) - log(1 - tanh(u)^2), the latter written stably as 2(log 2 - u - softplus(-2u))
        log_prob = -0.5 * eps.pow(2) - log_std - 0.5 * math.log(2.0 * math.pi)
        log_prob = log_prob - 2.0 * (math.log(2.0) - u - F.softplus(-2.0 * u))
        return torch.tanh(u), log_prob.sum(-1), torch.tanh(mean)


# ---- agent ------------------------------------------------------------------------------------
class SAC:
    """SAC agent. `update(batch)` performs one gradient step on critics, actor and α."""

    config_cls = SACConfig

    def __init__(self, obs_dim: int, act_dim: int, config: SACConfig | None = None,
                 device: Union[str, torch.device] = "cpu") -> None:
        self.obs_dim, self.act_dim = int(obs_dim), int(act_dim)
        self.config = config or self.config_cls()
        self.device = torch.device(device)
        cfg = self.config
        self.actor = Actor(obs_dim, act_dim, cfg.hidden).to(self.device)
        # one ensemble for every critic: members 0-1 are Q_reward,1..2, members 2.. belong to
        # subclasses (WCSAC's safety critics), so all critics share each batched pass
        self.n_safety = self._n_safety_members()
        self.critic = QEnsemble(2 + self.n_safety, obs_dim + act_dim, cfg.hidden).to(self.device)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.target_entropy = -float(act_dim)  # H_target = -|A|
        self.log_alpha = torch.tensor(math.log(cfg.alpha), device=self.device, requires_grad=cfg.autotune)
        self._build_extra()
        fused = {"fused": True} if self.device.type in ("cpu", "cuda") else {}
        self.critic_optimizer = torch.optim.Adam(self.critic.parameters(), lr=cfg.q_lr, **fused)
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=cfg.policy_lr, **fused)
        self.alpha_optimizer = torch.optim.Adam([self.log_alpha], lr=cfg.q_lr, **fused) if cfg.autotune else None
        self._target_pairs = list(zip(self.critic_target.parameters(), self.critic.parameters()))

    # hooks for subclasses (WCSAC adds safety critics and a safety term in the actor loss)
    def _n_safety_members(self) -> int:
        return 0

    def _build_extra(self) -> None:
        pass

    def _safety_critic_loss(self, batch: Batch, safe: torch.Tensor, safe_next: torch.Tensor,
                            info: Dict[str, torch.Tensor]) -> Optional[torch.Tensor]:
        """safe: (n_safety, B) online outputs at (s, a); safe_next: target outputs at (s', a')."""
        return None

    def _actor_safety_term(self, safe_pi: torch.Tensor, info: Dict[str, torch.Tensor]) -> Optional[torch.Tensor]:
        """safe_pi: (n_safety, B) online safety outputs at (s, π(s)), differentiable in the action."""
        return None

    def _after_actor_step(self, info: Dict[str, torch.Tensor]) -> None:
        pass

    def q_reward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        """Q_reward,1..2(s, a): (2, B)."""
        return self.critic(obs, act)[:2]

    # ---- acting ---------------------------------------------------------------------------------
    @property
    def alpha(self) -> float:
        return float(self.log_alpha.detach().exp())

    @torch.inference_mode()
    def act(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """Action in [-1, 1]^|A| for one observation (obs_dim,) or a batch (B, obs_dim)."""
        x = torch.as_tensor(np.asarray(obs, np.float32), device=self.device)
        single = x.ndim == 1
        x = x[None] if single else x
        if deterministic:  # tanh(μ): draws no random numbers, so evaluation never shifts training's RNG
            a = torch.tanh(self.actor(x)[0])
        else:
            a = self.actor.sample(x)[0]
        a = a.cpu().numpy()
        return a[0] if single else a

    # ---- learning -------------------------------------------------------------------------------
    def update(self, batch: Batch) -> Dict[str, torch.Tensor]:
        """One gradient step. Returns detached 0-d tensors (call float() only when logging)."""
        cfg = self.config
        info: Dict[str, torch.Tensor] = {}
        alpha = self.log_alpha.detach().exp()

        # critics: y = r + γ(1-done)(min_j Q'_j(s',a') - α log π(a'|s'))
        with torch.no_grad():
            next_act, next_log_pi, _ = self.actor.sample(batch.next_obs)
            critic_next = self.critic_target(batch.next_obs, next_act)
            q_next = critic_next[:2].min(0).values - alpha * next_log_pi
            y = batch.reward + cfg.gamma * (1.0 - batch.done) * q_next
        critic_out = self.critic(batch.obs, batch.act)
        q = critic_out[:2]                                          # (2, B)
        q_loss = (q - y).pow(2).mean(1).sum()                       # Σ_j E[(Q_j - y)^2]
        extra = self._safety_critic_loss(batch, critic_out[2:], critic_next[2:], info)
        critic_loss = q_loss if extra is None else q_loss + extra
        self.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optimizer.step()

        # actor: E[α log π(a|s) - min_j Q_j(s,a) (+ safety term)], gradients into the actor only
        act, log_pi, _ = self.actor.sample(batch.obs)
        critic_pi = self.critic(batch.obs, act)
        q_pi = critic_pi[:2].min(0).values
        actor_loss = (alpha * log_pi - q_pi).mean()
        safety = self._actor_safety_term(critic_pi[2:], info)
        if safety is not None:
            actor_loss = actor_loss + safety
        self.actor_optimizer.zero_grad(set_to_none=True)
        actor_loss.backward(inputs=list(self.actor.parameters()))
        self.actor_optimizer.step()

        # entropy temperature: E[-α (log π + H_target)]
        if self.alpha_optimizer is not None:
            alpha_loss = -(self.log_alpha.exp() * (log_pi.detach() + self.target_entropy)).mean()
            self.alpha_optimizer.zero_grad(set_to_none=True)
            alpha_loss.backward()
            self.alpha_optimizer.step()
            info["alpha_loss"] = alpha_loss.detach()
        self._after_actor_step(info)

        # targets: θ' ← (1-τ)θ' + τθ
        with torch.no_grad():
            for target, online in self._target_pairs:
                target.lerp_(online, cfg.tau)

        info.update(q_loss=q_loss.detach(), actor_loss=actor_loss.detach(), alpha=alpha,
                    q_reward=q.detach().mean(), entropy=-log_pi.detach().mean())
        return info

    # ---- checkpoints ------------------------------------------------------------------------------
    def _modules(self) -> Dict[str, nn.Module]:
        return {"actor": self.actor, "critic": self.critic, "critic_target": self.critic_target}

    def _optimizers(self) -> Dict[str, torch.optim.Optimizer]:
        opts = {"critic_optimizer": self.critic_optimizer, "actor_optimizer": self.actor_optimizer}
        if self.alpha_optimizer is not None:
            opts["alpha_optimizer"] = self.alpha_optimizer
        return opts

    def _extra_tensors(self) -> Dict[str, torch.Tensor]:
        return {"log_alpha": self.log_alpha}

    def state_dict(self) -> dict:
        """Everything needed to resume: weights, optimizer moments, α, config, dims.
        Contains only tensors and plain Python types (loadable with weights_only=True)."""
        cfg = asdict(self.config)
        cfg["hidden"] = list(cfg["hidden"])
        return {
            "algo": type(self).__name__,
            "obs_dim": self.obs_dim,
            "act_dim": self.act_dim,
            "config": cfg,
            "modules": {k: m.state_dict() for k, m in self._modules().items()},
            "optimizers": {k: o.state_dict() for k, o in self._optimizers().items()},
            "tensors": {k: t.detach().clone() for k, t in self._extra_tensors().items()},
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore `state_dict()` output; raises CheckpointError when it belongs to another agent."""
        try:
            if state.get("algo") != type(self).__name__:
                raise CheckpointError(f"checkpoint is for {state.get('algo')!r}, not {type(self).__name__}")
            if (state["obs_dim"], state["act_dim"]) != (self.obs_dim, self.act_dim):
                raise CheckpointError(f"checkpoint dims (obs {state['obs_dim']}, act {state['act_dim']}) != "
                                      f"agent dims (obs {self.obs_dim}, act {self.act_dim})")
            if list(state["config"].get("hidden", [])) != list(self.config.hidden):
                raise CheckpointError(f"checkpoint hidden sizes {state['config'].get('hidden')} != "
                                      f"agent hidden sizes {list(self.config.hidden)}")
            for k, m in self._modules().items():
                m.load_state_dict(state["modules"][k])
            for k, o in self._optimizers().items():
                o.load_state_dict(state["optimizers"][k])
            with torch.no_grad():
                for k, t in self._extra_tensors().items():
                    t.copy_(state["tensors"][k])
        except CheckpointError:
            raise
        except (KeyError, RuntimeError, ValueError, TypeError, AttributeError) as exc:
            raise CheckpointError(f"checkpoint does not match this {type(self).__name__}: {exc}") from exc

    def save(self, path: Union[str, os.PathLike]) -> None:
        """Write state_dict() as a core.weights file of kind "sac-checkpoint" (atomically)."""
        sd = self.state_dict()
        write_weights(path, "sac-checkpoint", {k: sd[k] for k in ("modules", "optimizers", "tensors")},
                      {"algo": sd["algo"], "obs_dim": sd["obs_dim"], "act_dim": sd["act_dim"], "agent": sd["config"]})

    @classmethod
    def load(cls, path: Union[str, os.PathLike], device: Union[str, torch.device] = "cpu"):
        """Build an agent from a checkpoint file (config and dims come from the file)."""
        state = load_checkpoint(path, device)
        if state["algo"] != cls.__name__:
            raise CheckpointError(f"checkpoint {os.fspath(path)!r} is for {state['algo']!r}, not {cls.__name__}")
        try:
            config = cls.config_cls.from_dict(state["config"])
        except (TypeError, ValueError) as exc:
            raise CheckpointError(f"checkpoint {os.fspath(path)!r} has an invalid config: {exc}") from exc
        agent = cls(state["obs_dim"], state["act_dim"], config, device)
        agent.load_state_dict(state)
        return agent


def load_checkpoint(path: Union[str, os.PathLike], device: Union[str, torch.device] = "cpu") -> dict:
    """The state_dict() layout of an SAC / WCSAC checkpoint file (core.weights.read_weights, kind
    "sac-checkpoint"; weights_only), with a clear CheckpointError for missing/corrupt files.
    Tensors load on the CPU; load_state_dict() moves them to the agent's `device`."""
    if not os.path.isfile(path):
        raise CheckpointError(f"checkpoint {os.fspath(path)!r} does not exist")
    try:
        wf = read_weights(path, "sac-checkpoint", check_manifest=False, what="checkpoint")
    except WeightsError as exc:
        raise CheckpointError(f"checkpoint {os.fspath(path)!r} is corrupt or not a weights-only "
                              f"SAC/WCSAC checkpoint: {exc}") from exc
    state = {"algo": wf.config["algo"], "obs_dim": wf.config["obs_dim"], "act_dim": wf.config["act_dim"],
             "config": wf.config["agent"], **wf.state}
    return state
