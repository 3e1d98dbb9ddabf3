"""Worst-Case SAC for the tracking controller (paper Fig. 4, eq. 10), two safety forms.

Reward critics Q_reward,1..2, actor and α are SAC's (core/rl/sac.py). The safety critic learns the
discounted cost return of the risk signal c; `safety_form` selects how it enters the actor loss:

"hinge" (the paper's eq. 10, fixed weight β, twin safety critics Q_safe,1..2):
    L(π)      = E[α log π(a|s) - min_j Q_reward,j(s,a) + β max(0, min_j Q_safe,j(s,a) - d)]
    L(Q_safe) = Σ_j E[(Q_safe,j(s,a) - y_c)^2],   y_c = c + γ(1-done) agg_j Q'_safe,j(s',a')
    The paper gives eq. 10 only; the target's aggregation over the twin critics, `safety_target`, is
    "max" by default: pessimistic for a cost. TD3/SAC's clipped double-Q (min) fights the
    over-estimation of a reward; on a cost the same min is optimism that compounds through the
    bootstrap: measured on a 58k-frame controller replay, the min target sat at -0.01 against a
    realised discounted cost of 0.29, the hinge never acting (training/safety_critic.py), while
    max rose to 0.22 in 4k updates and mean to 0.11.

"cvar" (Yang et al. 2021, Gaussian safety critic N(Qc, Vc), learned multiplier κ ≥ 0):
    Q̂c  = c + γ(1-done) Qc'(s',a')
    V̂c  = c² + (1-done)(2γ c Qc' + γ² Vc' + γ² Qc'²) - Qc(s,a)²
    L(Qc) = E[(Qc - Q̂c)^2],  L(Vc) = E[Vc + V̂c - 2 sqrt(Vc V̂c)]   (2-Wasserstein), Vc, V̂c ≥ ε
    CVaR_α(s,a) = Qc + φ(Φ⁻¹(α))/α · sqrt(Vc)
    L(π)  = E[α_ent log π(a|s) - min_j Q_reward,j(s,a) + κ CVaR_α(s,a)]
    L(κ)  = κ (d - E[CVaR_α(s, π(s))])        (κ grows while the CVaR exceeds d)

d is the limit in discounted-cost-return units. From an episode budget `cost_lim` over
`episode_len` = T steps: d = cost_lim (1-γ^T) / ((1-γ) T) (the discounted return of spending
cost_lim/T every step), see `cost_limit_d`.
"""
from __future__ import annotations

from dataclasses import dataclass
from statistics import NormalDist
from typing import Dict, Optional

import torch
import torch.nn.functional as F

from stgat_hrl_ros.core.rl.replay import Batch
from stgat_hrl_ros.core.rl.sac import SAC, CheckpointError, SACConfig

SAFETY_FORMS = ("hinge", "cvar")
SAFETY_TARGETS = ("max", "mean", "min")     # aggregation of the twin safety critics in the hinge target


def aggregate_safety_target(safe_next: torch.Tensor, how: str) -> torch.Tensor:
    """(n, B) target safety-critic outputs at (s', a') -> (B,): their max, mean or min."""
    if how == "max":
        return safe_next.max(0).values
    if how == "mean":
        return safe_next.mean(0)
    if how == "min":
        return safe_next.min(0).values
    raise ValueError(f"safety_target must be one of {SAFETY_TARGETS}, got {how!r}")


def cost_limit_d(cost_lim: float, episode_len: int, gamma: float) -> float:
    """d = cost_lim (1-γ^T) / ((1-γ) T): an episode cost budget as a discounted-return limit."""
    return cost_lim * (1.0 - gamma ** episode_len) / ((1.0 - gamma) * episode_len)


def cvar_coefficient(risk_level: float) -> float:
    """φ(Φ⁻¹(α)) / α for the standard normal; α = 1 gives 0 (mean only, SAC-Lagrangian)."""
    if not 0.0 < risk_level <= 1.0:
        raise ValueError(f"risk_level α must be in (0, 1], got {risk_level}")
    if risk_level == 1.0:
        return 0.0
    n = NormalDist()
    return n.pdf(n.inv_cdf(risk_level)) / risk_level


def gaussian_safety_targets(c: torch.Tensor, done: torch.Tensor, gamma: float, qc: torch.Tensor,
                            qc_next: torch.Tensor, vc_next: torch.Tensor, eps: float = 1e-8):
    """Targets of the Gaussian safety critic (no gradient; qc is the online Qc(s,a)):
    Q̂c = c + γ(1-done) Qc',  V̂c = c² + (1-done)(2γ c Qc' + γ² Vc' + γ² Qc'²) - Qc², clamped ≥ ε."""
    not_done = 1.0 - done
    qc_hat = c + gamma * not_done * qc_next
    vc_hat = c.pow(2) + not_done * (2.0 * gamma * c * qc_next + gamma ** 2 * vc_next + gamma ** 2 * qc_next.pow(2)) - qc.pow(2)
    return qc_hat.detach(), vc_hat.clamp(min=eps).detach()


def wasserstein_vc_loss(vc: torch.Tensor, vc_hat: torch.Tensor) -> torch.Tensor:
    """Variance part of the 2-Wasserstein distance between N(·, Vc) and N(·, V̂c): E[Vc + V̂c - 2 sqrt(Vc V̂c)]."""
    return (vc + vc_hat - 2.0 * (vc * vc_hat).sqrt()).mean()


def cvar_alpha(qc: torch.Tensor, vc: torch.Tensor, coef: float) -> torch.Tensor:
    """CVaR_α = Qc + φ(Φ⁻¹(α))/α · sqrt(Vc), with coef = cvar_coefficient(α)."""
    return qc + coef * vc.sqrt()


@dataclass
class WCSACConfig(SACConfig):
    """SAC hyper-parameters plus the safety constraint."""

    safety_form: str = "cvar"     # "hinge" (paper eq. 10) | "cvar" (Yang et al. 2021)
    cost_lim: float = 25.0        # episode cost budget (undiscounted sum of c per episode)
    episode_len: int = 1000       # [steps] T used to turn cost_lim into d
    d: Optional[float] = None     # limit in Q_safe units; None -> cost_limit_d(cost_lim, T, γ)
    beta: float = 10.0            # hinge weight β (fixed)
    safety_target: str = "max"    # hinge: twin-critic aggregation in the target (SAFETY_TARGETS, module docstring)
    risk_level: float = 0.5       # CVaR risk level α (1 = risk neutral)
    kappa_init: float = 0.0       # initial multiplier κ
    kappa_lr: float = 1e-2        # multiplier learning rate (larger than the critics')
    var_eps: float = 1e-8         # ε: lower clamp of Vc and V̂c

    def __post_init__(self) -> None:
        if self.safety_form not in SAFETY_FORMS:
            raise ValueError(f"safety_form must be one of {SAFETY_FORMS}, got {self.safety_form!r}")
        if self.safety_target not in SAFETY_TARGETS:
            raise ValueError(f"safety_target must be one of {SAFETY_TARGETS}, got {self.safety_target!r}")

    @property
    def limit(self) -> float:
        return self.d if self.d is not None else cost_limit_d(self.cost_lim, self.episode_len, self.gamma)


class WCSAC(SAC):
    """SAC with a safety critic and a constrained actor loss (see module docstring).

    The safety critic is members 2-3 of SAC's critic ensemble: (Q_safe,1, Q_safe,2) for "hinge",
    (Qc, Vc before softplus) for "cvar"; the target network and the fused optimizer step cover it.
    """

    config_cls = WCSACConfig

    def _n_safety_members(self) -> int:
        return 2

    def _build_extra(self) -> None:
        cfg: WCSACConfig = self.config
        self.d = float(cfg.limit)
        if cfg.safety_form == "cvar":
            self.cvar_coef = cvar_coefficient(cfg.risk_level)
            # Lagrange multiplier κ ≥ 0 (projected after each step)
            self.kappa_t = torch.tensor(float(cfg.kappa_init), device=self.device, requires_grad=True)
            self.kappa_optimizer = torch.optim.Adam([self.kappa_t], lr=cfg.kappa_lr,
                                                    fused=self.device.type in ("cpu", "cuda"))

    @property
    def kappa(self) -> float:
        """The constraint weight: learned κ (cvar) or the fixed β (hinge)."""
        return float(self.kappa_t.detach()) if self.config.safety_form == "cvar" else float(self.config.beta)

    # ---- safety critic views ---------------------------------------------------------------------------
    def _qc_vc(self, safe: torch.Tensor):
        """(Qc, Vc) from the two safety members; Vc = softplus(·) clamped ≥ ε."""
        return safe[0], F.softplus(safe[1]).clamp(min=self.config.var_eps)

    def q_safe(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        """Raw safety members at (s, a): (2, B) = Q_safe,1..2 (hinge) or (Qc, Vc pre-activation) (cvar)."""
        return self.critic(obs, act)[2:]

    def safety_value(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        """What the constraint compares with d: min_j Q_safe,j (hinge) or CVaR_α (cvar)."""
        return self._safety_value(self.q_safe(obs, act))

    def _safety_value(self, safe: torch.Tensor) -> torch.Tensor:
        if self.config.safety_form == "hinge":
            return safe.min(0).values
        qc, vc = self._qc_vc(safe)
        return cvar_alpha(qc, vc, self.cvar_coef)

    # ---- SAC hooks -------------------------------------------------------------------------------------
    def _safety_critic_loss(self, batch: Batch, safe: torch.Tensor, safe_next: torch.Tensor,
                            info: Dict[str, torch.Tensor]) -> torch.Tensor:
        cfg: WCSACConfig = self.config
        c, gamma = batch.cost, cfg.gamma
        if cfg.safety_form == "hinge":
            # y_c = c + γ(1-done) agg_j Q'_safe,j(s', a')
            y_c = (c + gamma * (1.0 - batch.done) * aggregate_safety_target(safe_next, cfg.safety_target)).detach()
            loss = (safe - y_c).pow(2).mean(1).sum()
            info.update(q_safe_loss=loss.detach(), q_safe=safe.detach().mean())
            return loss
        qc, vc = self._qc_vc(safe)                      # with gradients: these are their own losses
        qc_next, vc_next = self._qc_vc(safe_next)       # target network (no gradient)
        qc_hat, vc_hat = gaussian_safety_targets(c, batch.done, gamma, qc.detach(), qc_next, vc_next, cfg.var_eps)
        qc_loss = (qc - qc_hat).pow(2).mean()
        vc_loss = wasserstein_vc_loss(vc, vc_hat)
        info.update(qc_loss=qc_loss.detach(), vc_loss=vc_loss.detach(), qc=qc.detach().mean(), vc=vc.detach().mean())
        return qc_loss + vc_loss

    def _actor_safety_term(self, safe_pi: torch.Tensor, info: Dict[str, torch.Tensor]) -> torch.Tensor:
        cfg: WCSACConfig = self.config
        value = self._safety_value(safe_pi)             # min_j Q_safe,j(s, π(s)) or CVaR_α(s, π(s))
        info["safety_value"] = value.detach().mean()
        # share of the batch where the constraint binds (min_j Q_safe,j > d, or CVaR_a > d)
        info["hinge_active"] = (value.detach() > self.d).float().mean()
        if cfg.safety_form == "hinge":
            return cfg.beta * (value - self.d).clamp(min=0.0).mean()        # β max(0, min_j Q_safe,j - d)
        self._cvar_pi = value.detach().mean()
        return (self.kappa_t.detach() * value).mean()                       # κ CVaR_α(s, π(s))

    def _after_actor_step(self, info: Dict[str, torch.Tensor]) -> None:
        if self.config.safety_form != "cvar":
            return
        kappa_loss = self.kappa_t * (self.d - self._cvar_pi)                 # L(κ) = κ (d - CVaR)
        self.kappa_optimizer.zero_grad(set_to_none=True)
        kappa_loss.backward()
        self.kappa_optimizer.step()
        with torch.no_grad():
            self.kappa_t.clamp_(min=0.0)                                     # κ ≥ 0
        info.update(kappa=self.kappa_t.detach().clone(), kappa_loss=kappa_loss.detach())

    # ---- checkpoints -------------------------------------------------------------------------------------
    def _optimizers(self):
        opts = super()._optimizers()
        if self.config.safety_form == "cvar":
            opts["kappa_optimizer"] = self.kappa_optimizer
        return opts

    def _extra_tensors(self):
        t = super()._extra_tensors()
        if self.config.safety_form == "cvar":
            t["kappa"] = self.kappa_t
        return t

    def load_state_dict(self, state: dict) -> None:
        form = state.get("config", {}).get("safety_form")
        if form is not None and form != self.config.safety_form:
            raise CheckpointError(f"checkpoint safety_form {form!r} != agent safety_form {self.config.safety_form!r}")
        super().load_state_dict(state)
