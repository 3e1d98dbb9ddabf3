"""Off-policy training loop of the hierarchical policies (demonstration-initialised SAC / WCSAC).

Phases (all resumable; the phase and counters live in the checkpoint):
  1. demo      run the classical stage (expert) for `demo_steps` env steps; every transition goes
               into the replay buffer, every (state, expert action) into the demo buffer.
  2. bc        `bc_updates` behaviour-cloning steps of the actor (MSE of tanh(mu) to the expert
               action, log sigma pulled to `bc_log_std`), then `critic_warmup_updates` critic-only
               updates, so the RL phase starts from the classical behaviour with fitted critics.
  3. rl        the agent acts (stochastic policy), SAC/WCSAC `update()` every `update_every` env
               steps, plus a BC regulariser step on expert labels of the visited states (DAgger
               style; weight annealed bc_weight -> bc_weight_final).
Every `eval_every` env steps (and once after BC): deterministic evaluation on fixed validation
seeds (val_seed_base + i, never used for training and < 100000); the best actor by
(success rate, mean return) is kept. Checkpoints every `checkpoint_every_s` of wall time and at
the end: agent (with optimizers), replay buffer, demo buffer, counters, RNG states.

Episodes are fresh (seed seed_base + e) or, with `replay_share` > 0, replays of training
episodes that failed (training.scenario_replay; the pool is in the checkpointed state).

Outputs under --out: train.csv (episodes), updates.csv, eval.csv, curves.png, ckpt/, and
weights/hrl_<stage>_<context>_<scenario>.pt + .json manifest (sha256, config, seeds, metrics);
weights/steps/ keeps every evaluated actor (`<name>.<phase>.<env step>.pt`), for a validation
larger than the run's own to choose among them.
"""
from __future__ import annotations

import csv
import io
import json
import time
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np
import torch

from ..core.files import atomic_write_bytes, atomic_write_json
from ..core.planning.sac_planner import SACPlannerParams
from ..core.rl.replay import ReplayBuffer
from ..core.rl.sac import SAC, SACConfig, load_checkpoint
from ..core.rl.wcsac import WCSAC, WCSACConfig
from ..core.weights import policy_file_stem, read_manifest, save_policy, write_manifest
from .envs import ControllerEnv, FlatEnv, PlannerEnv
from .scenario_replay import ScenarioReplay

STAGES = ("controller", "planner", "flat")


# ------------------------------------------------------------------------------------ helpers
class DemoBuffer:
    """Ring of (state, expert action) pairs for the BC loss; seeded sampling; npz persistence."""

    def __init__(self, obs_dim: int, act_dim: int, capacity: int = 200_000, seed: int = 0):
        self.obs = np.zeros((capacity, obs_dim), np.float32)
        self.act = np.zeros((capacity, act_dim), np.float32)
        self.capacity, self.pos, self.size = capacity, 0, 0
        self.rng = np.random.default_rng(seed + 17)

    def add(self, obs, act) -> None:
        self.obs[self.pos], self.act[self.pos] = obs, act
        self.pos = (self.pos + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, n: int):
        idx = self.rng.integers(0, self.size, size=n)
        return torch.from_numpy(self.obs[idx]), torch.from_numpy(self.act[idx])

    def save(self, path) -> None:
        import io

        buf = io.BytesIO()
        np.savez(buf, obs=self.obs[:self.size], act=self.act[:self.size],
                 meta=np.array(json.dumps({"pos": self.pos, "size": self.size, "rng": self.rng.bit_generator.state})))
        atomic_write_bytes(path, buf.getvalue())

    def load(self, path) -> None:
        with np.load(path, allow_pickle=False) as d:
            meta = json.loads(str(d["meta"]))
            n = int(meta["size"])
            self.obs[:n], self.act[:n] = d["obs"], d["act"]
        self.size, self.pos = n, int(meta["pos"])
        self.rng.bit_generator.state = meta["rng"]


def bc_step(agent: SAC, demo: DemoBuffer, batch: int, weight: float, log_std_target: Optional[float]) -> float:
    """One actor step on weight * [MSE(tanh(mu(s)), a_expert) (+ (log sigma - target)^2)]."""
    obs, act = demo.sample(batch)
    mean, log_std = agent.actor(obs)
    loss = (torch.tanh(mean) - 0.97 * act).pow(2).sum(-1).mean()
    if log_std_target is not None:
        loss = loss + 0.1 * (log_std - log_std_target).pow(2).sum(-1).mean()
    agent.actor_optimizer.zero_grad(set_to_none=True)
    (weight * loss).backward()
    agent.actor_optimizer.step()
    return float(loss.detach())


def critic_step(agent: SAC, batch) -> float:
    """A critic-only update: SAC.update() (critics, safety critics, targets) with the actor, the
    entropy temperature, the multipliers and their optimizers restored afterwards, so the
    demonstration-initialised actor is untouched while the critics fit."""
    import copy

    keep_actor = copy.deepcopy(agent.actor.state_dict())
    keep_opt = copy.deepcopy(agent.actor_optimizer.state_dict())
    keep_alpha = agent.log_alpha.detach().clone()
    keep_alpha_opt = copy.deepcopy(agent.alpha_optimizer.state_dict()) if agent.alpha_optimizer else None
    extra = {k: t.detach().clone() for k, t in getattr(agent, "_extra_tensors", dict)().items()}
    info = agent.update(batch)
    agent.actor.load_state_dict(keep_actor)
    agent.actor_optimizer.load_state_dict(keep_opt)
    with torch.no_grad():
        agent.log_alpha.copy_(keep_alpha)
        for k, t in getattr(agent, "_extra_tensors", dict)().items():
            t.copy_(extra[k])
    if keep_alpha_opt is not None:
        agent.alpha_optimizer.load_state_dict(keep_alpha_opt)
    return float(info["q_loss"])


def store_step(env, buf: ReplayBuffer, obs, act, env_act=None):
    """Step `env` with env_act (default: act) and store (obs, act, reward, cost, next_obs,
    terminated) in `buf`, the action as the policy gave it and info["cost"] (0 if absent) as the
    safety cost. Returns (next_obs, reward, cost, terminated, truncated, info). The one transition
    step of both off-policy loops (this module's and training.toys.train_off_policy)."""
    next_obs, reward, terminated, truncated, info = env.step(act if env_act is None else env_act)
    cost = float(info.get("cost", 0.0))
    buf.add(obs, act, reward, cost, next_obs, float(terminated))
    return next_obs, reward, cost, terminated, truncated, info


def _tensorboard(out: Path):
    """A TensorBoard writer on OUT/tb (the CSV logs' scalars, step = env step), or None where the
    tensorboard package is not installed (the CSV logs and PNG curves are written either way)."""
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        print("tensorboard not installed: CSV logs and PNG curves only (pip install tensorboard)", flush=True)
        return None
    return SummaryWriter(log_dir=str(out / "tb"))


class _CSV:
    """One CSV log (appended across resumes); its numeric columns also go to TensorBoard as
    `<tag>/<column>` at step `env_step`."""

    def __init__(self, path: Path, fields: List[str], tb=None, tag: str = ""):
        new = not path.is_file()
        if not new:     # a resumed run keeps the columns its log was started with
            with open(path, newline="") as fh:
                fields = next(csv.reader(fh), None) or fields
        self.path, self.fields, self.tb, self.tag = path, fields, tb, tag
        self.fh = open(path, "a", newline="")
        self.w = csv.DictWriter(self.fh, fieldnames=fields, extrasaction="ignore")
        if new:
            self.w.writeheader()

    def row(self, d: Dict) -> None:
        self.w.writerow({k: (round(v, 5) if isinstance(v, float) else v) for k, v in d.items()})
        self.fh.flush()
        if self.tb is not None and "env_step" in d:
            for k in self.fields:
                v = d.get(k)
                if k != "env_step" and isinstance(v, (int, float)) and not isinstance(v, bool):
                    self.tb.add_scalar(f"{self.tag}/{k}", float(v), int(d["env_step"]))

    def close(self):
        self.fh.close()
        if self.tb is not None:
            self.tb.flush()


def _scenarios(arg: str):
    return ("roundabout", "fiveway") if arg == "both" else (arg,)


def state_fields(stage: str, cfg: Dict):
    """The stage's state field set named by cfg["state"] (PLANNER_STATES / CONTROLLER_STATES; default map)."""
    from ..core.control.wcsac_controller import CONTROLLER_STATES
    from ..core.planning.sac_planner import PLANNER_STATES

    states = {"planner": PLANNER_STATES, "controller": CONTROLLER_STATES}[stage]
    name = cfg.get("state") or "map"
    if name not in states:
        raise ValueError(f"state {name!r} is not a {stage} state; known: {', '.join(states)}")
    return states[name]


def planner_yield_range(cfg: Dict) -> float:
    """[m] the planner's yield-zone distance scale (SACPlannerParams.yield_range), recorded in its weights."""
    r = float(cfg.get("planner_yield_range", SACPlannerParams.yield_range))
    if r <= 0.0:
        raise ValueError(f"planner_yield_range must be > 0 m, got {r}")
    return r


def make_stage_env(stage: str, cfg: Dict, scenarios, controller_weights=None):
    common = dict(scenarios=scenarios, sensor=cfg["sensor"], vehicles=cfg["vehicles"],
                  time_limit_s=cfg["time_limit_s"], seed=cfg["seed"])
    if stage != "flat":
        common["stgat_weights"] = cfg.get("stgat_weights")
    if stage == "controller":
        return ControllerEnv(context=cfg["context"], prediction=cfg["prediction"],
                             perturb_plans=cfg["perturb_plans"], state_fields=state_fields(stage, cfg),
                             control_reward_overrides=cfg.get("control_reward_overrides"), **common)
    if stage == "planner":
        policy, cctx = None, cfg.get("controller_context", cfg["context"])
        if controller_weights:
            from ..core.weights import PolicyNet

            policy = PolicyNet(controller_weights, expect={"stage": "controller"})
            cctx = policy.meta["context"]
        return PlannerEnv(context=cfg["context"], prediction=cfg["prediction"], terminal=cfg["planner_terminal"],
                          lat_acc_max=cfg["lat_acc_max"], path_reward_overrides=cfg.get("path_reward_overrides"),
                          controller_policy=policy, controller_context=cctx, state_fields=state_fields(stage, cfg),
                          time_cost=cfg.get("planner_time_cost", 0.0), yield_range=planner_yield_range(cfg), **common)
    if stage == "flat":
        return FlatEnv(control_reward_overrides=cfg.get("control_reward_overrides"), **common)
    raise ValueError(f"stage must be one of {STAGES}, got {stage!r}")


def make_agent(stage: str, cfg: Dict, obs_dim: int, act_dim: int) -> SAC:
    sac = dict(cfg["sac"])
    if stage == "controller":
        return WCSAC(obs_dim, act_dim, WCSACConfig.from_dict({**sac, **cfg["wcsac"]}))
    return SAC(obs_dim, act_dim, SACConfig.from_dict(sac))


def evaluate_actor(env, policy, seeds: List[int], scenarios) -> Dict:
    """Deterministic episodes on fixed seeds for each scenario; policy=None runs the expert."""
    res = {"episodes": 0, "success": 0, "returns": [], "cost": [], "outcomes": {}}
    for sc in scenarios:
        for seed in seeds:
            obs, info = env.reset(seed=seed, options={"scenario": sc, "perturb": False})
            ret, cost = 0.0, 0.0
            while True:
                a = info["expert_action"] if policy is None else policy(obs)
                obs, r, te, tr, info = env.step(a)
                ret += r
                cost += info["cost"]
                if te or tr:
                    break
            o = info["outcome"]
            res["episodes"] += 1
            res["success"] += o == "success"
            res["outcomes"][o] = res["outcomes"].get(o, 0) + 1
            res["returns"].append(ret)
            res["cost"].append(cost)
    n = max(res["episodes"], 1)
    return {"episodes": res["episodes"], "success_rate": res["success"] / n,
            "mean_return": float(np.mean(res["returns"])), "mean_cost": float(np.mean(res["cost"])),
            "outcomes": res["outcomes"]}


def plot_curves(out: Path) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except Exception:  # pragma: no cover
        return
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    tr = out / "train.csv"
    ev = out / "eval.csv"
    if tr.is_file():
        rows = list(csv.DictReader(open(tr)))
        if rows:
            x = [int(r["env_step"]) for r in rows]
            ret = np.array([float(r["return"]) for r in rows])
            k = max(1, len(ret) // 20)
            sm = np.convolve(ret, np.ones(k) / k, mode="same")
            axes[0].plot(x, ret, ".", alpha=0.3)
            axes[0].plot(x, sm)
            axes[0].set_title("training episode return")
            fresh = [r for r in rows if r.get("replayed") != "1"]     # replayed episodes are the hard ones
            if fresh:
                k = max(1, len(fresh) // 20)
                succ = np.array([r["outcome"] == "success" for r in fresh], float)
                axes[1].plot([int(r["env_step"]) for r in fresh], np.convolve(succ, np.ones(k) / k, mode="same"))
            axes[1].set_title("training success, fresh episodes (moving avg)")
    if ev.is_file():
        rows = list(csv.DictReader(open(ev)))
        if rows:
            x = [int(r["env_step"]) for r in rows]
            p = np.array([float(r["success_rate"]) for r in rows])
            n = np.array([max(1, sum(json.loads(r["outcomes"]).values())) for r in rows])
            axes[2].errorbar(x, p, yerr=np.sqrt(p * (1 - p) / n), fmt="o-", capsize=3,
                             label=f"policy (± 1 SE, {int(n[-1])} episodes)")
            axes[2].plot(x, [float(r["expert_success_rate"]) for r in rows], "--", label="classical expert")
            axes[2].set_ylim(-0.05, 1.05)
            axes[2].legend()
            axes[2].set_title("validation success rate")
    for a in axes:
        a.set_xlabel("env steps")
    fig.tight_layout()
    fig.savefig(out / "curves.png", dpi=80)
    plt.close(fig)


# ------------------------------------------------------------------------------------ train
class _Run:
    """One training run's state: configuration, environment (the learner's: it steps the episodes
    of the local loop, and only evaluates with rollout workers), agent, buffers, counters, logs,
    checkpoints and exports. The loops (_local_loop, training.rollouts.ray_loop) drive it."""

    def __init__(self, stage: str, scenario: str, steps: int, out: str, resume: bool, config: str,
                 overrides: Optional[Dict], controller_weights: Optional[str], progress: bool,
                 max_wall_s: Optional[float], command: Optional[str] = None):
        from tqdm import tqdm

        from .config import load_config

        torch.set_num_threads(1)
        cfg = load_config(config, overrides=overrides)
        cfg["stage"], cfg["scenario"], cfg["steps"] = stage, scenario, int(steps)
        if stage == "flat":
            cfg["context"] = "mlp"
        self.stage, self.scenario, self.steps, self.cfg = stage, scenario, int(steps), cfg
        self.controller_weights, self.max_wall_s = controller_weights, max_wall_s
        self.out = out = Path(out)
        self.ck = ck = out / "ckpt"
        ck.mkdir(parents=True, exist_ok=True)
        self.scen = _scenarios(scenario)
        torch.manual_seed(cfg["seed"])
        self.env = env = make_stage_env(stage, cfg, self.scen, controller_weights)
        self.obs_dim, self.act_dim = obs_dim, act_dim = env.obs_dim, env.action_space.shape[0]
        self.agent = make_agent(stage, cfg, obs_dim, act_dim)
        self.buf = ReplayBuffer(obs_dim, act_dim, int(cfg["sac"]["buffer_size"]), seed=cfg["seed"])
        self.demo = DemoBuffer(obs_dim, act_dim, int(cfg["sac"]["buffer_size"]), seed=cfg["seed"])
        self.st = {"phase": "demo", "env_steps": 0, "demo_steps": 0, "rl_steps": 0, "updates": 0, "episodes": 0,
                   "wall_s": 0.0, "best": None, "bc_done": 0, "critic_done": 0, "evals": 0}
        if resume and (ck / "state.json").is_file():
            self.st = json.loads((ck / "state.json").read_text())
            self.agent.load_state_dict(load_checkpoint(ck / "agent.pt"))
            self.buf = ReplayBuffer.load(ck / "replay.npz", capacity=int(cfg["sac"]["buffer_size"]))
            self.demo.load(ck / "demo.npz")
            torch.set_rng_state(torch.load(ck / "torch_rng.pt", weights_only=True))
            print(f"resumed {stage} at phase {self.st['phase']}, env step {self.st['env_steps']}", flush=True)
        elif not resume:
            for f in ("train.csv", "updates.csv", "eval.csv"):
                if (out / f).is_file():
                    (out / f).unlink()
        self.replay = ScenarioReplay(cfg, self.st, self.scen)
        self.name = policy_file_stem(stage, cfg["context"], scenario)
        (out / "weights").mkdir(exist_ok=True)
        meta = {"stage": stage, "context": cfg["context"], "scenario": scenario, "prediction": cfg["prediction"],
                "controller_context": cfg["context"] if stage == "controller" else None}
        if cfg["prediction"] == "stgat" or cfg["context"] == "stgat":
            from ..core.files import sha256_file
            from ..core.prediction.stgat import DEFAULT_WEIGHTS

            meta["stgat_sha256"] = sha256_file(cfg.get("stgat_weights") or DEFAULT_WEIGHTS)
        if stage in ("planner", "controller"):
            meta["state"] = cfg.get("state") or "map"
            meta["state_fields"] = list(state_fields(stage, cfg))
        if stage == "planner":
            meta["controller_context"] = getattr(env, "controller_context", "none")
            meta["controller_weights_sha256"] = (env.controller_policy.sha256 if env.controller_policy else None)
            meta["yield_range"] = planner_yield_range(cfg)
        self.meta = meta
        self.command = command     # the command line that started the run, for the manifests
        tb = _tensorboard(out)
        self.train_csv = _CSV(out / "train.csv", ["env_step", "episode", "phase", "scenario", "seed", "outcome",
                                                  "return", "cost", "length", "replayed", "wall_s"], tb, "train")
        self.upd_csv = _CSV(out / "updates.csv", ["update", "env_step", "q_loss", "actor_loss", "alpha", "entropy",
                                                  "q_reward", "q_safe", "safety_value", "hinge_active", "bc_weight",
                                                  "bc_loss", "wall_s"], tb, "updates")
        self.eval_csv = _CSV(out / "eval.csv", ["env_step", "phase", "success_rate", "mean_return", "mean_cost",
                                                "outcomes", "expert_success_rate", "wall_s"], tb, "validation")
        self.val_seeds = [int(cfg["val_seed_base"]) + i for i in range(int(cfg["eval_episodes"]))]
        self.t_start = time.time() - self.st["wall_s"]
        self.last_ck = time.time()
        self.total = int(cfg["demo_steps"]) + int(steps)
        self.bar = tqdm(total=self.total, initial=min(self.st["env_steps"], self.total),
                        desc=f"train {stage}@{scenario}", disable=not progress, unit="step")
        self.expert_eval = None
        self.bc_w0, self.bc_w1 = float(cfg["bc_weight"]), float(cfg["bc_weight_final"])
        self.last_info: Dict = {}
        self.stop = False

    # ---- what both loops share
    def wall(self) -> float:
        return time.time() - self.t_start

    def should_stop(self) -> bool:
        """A wall-time budget or a SIGTERM: stop (checkpointed, resumable)."""
        if self.max_wall_s is not None and self.wall() > self.max_wall_s:
            print("wall-time budget reached", flush=True)
            return True
        if self.stop:
            print("SIGTERM: stopping (checkpointed, resume with --resume)", flush=True)
            return True
        return False

    def save_ckpt(self) -> None:
        st = self.st
        st["wall_s"] = self.wall()
        self.agent.save(self.ck / "agent.pt")
        self.buf.save(self.ck / "replay.npz")
        self.demo.save(self.ck / "demo.npz")
        b = io.BytesIO()
        torch.save(torch.get_rng_state(), b)
        atomic_write_bytes(self.ck / "torch_rng.pt", b.getvalue())
        atomic_write_json(self.ck / "state.json", st)

    def maybe_ckpt(self) -> None:
        every = float(self.cfg["checkpoint_every_s"])
        if every > 0 and time.time() - self.last_ck >= every:
            self.save_ckpt()
            self.last_ck = time.time()

    def export(self, path: Path, metrics: Dict) -> Dict:
        agent, cfg, st = self.agent, self.cfg, self.st
        sha = save_policy(path, agent.actor.state_dict(), self.obs_dim, self.act_dim, cfg["sac"]["hidden"], self.meta,
                          critic_state=agent.critic.state_dict(), n_critics=2 + agent.n_safety)
        return write_manifest(
            path, sha, "policy", **self.meta, obs_dim=self.obs_dim, act_dim=self.act_dim, config=cfg, metrics=metrics,
            train_seeds=[int(cfg["seed_base"]), int(cfg["seed_base"]) + st["episodes"]], val_seeds=self.val_seeds,
            replayed_episodes=st.get("replayed_episodes", 0), env_steps=st["env_steps"], demo_steps=st["demo_steps"],
            rl_steps=st["rl_steps"], updates=st["updates"],
            wall_s=round(self.wall(), 1), torch=torch.__version__,
            **({"command": self.command} if self.command else {}))

    def do_eval(self, phase: str) -> Dict:
        st = self.st
        if self.expert_eval is None:
            self.expert_eval = st.get("expert_eval") or evaluate_actor(self.env, None, self.val_seeds, self.scen)
            st["expert_eval"] = self.expert_eval
        m = evaluate_actor(self.env, lambda o: self.agent.act(o, deterministic=True), self.val_seeds, self.scen)
        st["evals"] += 1
        self.eval_csv.row({"env_step": st["env_steps"], "phase": phase, "success_rate": m["success_rate"],
                           "mean_return": m["mean_return"], "mean_cost": m["mean_cost"],
                           "outcomes": json.dumps(m["outcomes"]), "expert_success_rate": self.expert_eval["success_rate"],
                           "wall_s": self.wall()})
        key = [m["success_rate"], m["mean_return"]]
        if st["best"] is None or key > st["best"]["key"]:
            st["best"] = {"key": key, "env_step": st["env_steps"], "phase": phase, **m}
            self.export(self.out / "weights" / f"{self.name}.best.pt", m)
        # every evaluated actor is kept, so that a larger validation than the run's own can choose among them
        self.export(self.out / "weights" / "steps" / f"{self.name}.{phase}.{st['env_steps']:08d}.pt", m)
        plot_curves(self.out)
        return m

    def bc_phase(self) -> None:
        """Behaviour cloning on the demonstrations, critic warm-up, the first evaluation."""
        cfg, st, agent = self.cfg, self.st, self.agent
        n_bc, n_cr = int(cfg["bc_updates"]), int(cfg["critic_warmup_updates"])
        while st["bc_done"] < n_bc:
            self.last_info["bc_loss"] = bc_step(agent, self.demo, agent.config.batch_size, 1.0, cfg["bc_log_std"])
            st["bc_done"] += 1
        while st["critic_done"] < n_cr:
            critic_step(agent, self.buf.sample(agent.config.batch_size))
            st["critic_done"] += 1
        st["phase"] = "rl"
        self.do_eval("bc")
        self.save_ckpt()

    def update(self) -> None:
        """`updates_per` gradient updates (SAC / WCSAC + the annealed BC step), logged every log_every."""
        cfg, st, agent = self.cfg, self.st, self.agent
        frac = min(1.0, st["rl_steps"] / max(self.steps, 1))
        bc_w = self.bc_w0 + (self.bc_w1 - self.bc_w0) * frac
        for _ in range(int(cfg["updates_per"])):
            uinfo = agent.update(self.buf.sample(agent.config.batch_size))
            bl = bc_step(agent, self.demo, agent.config.batch_size, bc_w, None) if bc_w > 0 else 0.0
            st["updates"] += 1
            if st["updates"] % int(cfg["log_every"]) == 0:
                self.upd_csv.row({"update": st["updates"], "env_step": st["env_steps"], "bc_loss": bl,
                                  "bc_weight": bc_w, "wall_s": self.wall(),
                                  **{k: float(v) for k, v in uinfo.items()}})

    def start_episode(self, env):
        """Reset `env` to the run's next episode (training.scenario_replay picks fresh or replayed);
        returns (obs, info, (seed, replayed))."""
        seed, scenario, replayed = self.replay.choose(self.st["episodes"])
        o, info = env.reset(seed=seed, options={"scenario": scenario})
        return o, info, (seed, replayed)

    def episode_done(self, episode: int, seed: int, scenario, outcome: str, ret: float, cost: float,
                     length: int, phase: Optional[str] = None, replayed: bool = False) -> None:
        st = self.st
        self.replay.record(seed, scenario, outcome, replayed)
        self.train_csv.row({"env_step": st["env_steps"], "episode": episode, "phase": phase or st["phase"],
                            "scenario": scenario, "seed": seed, "outcome": outcome, "return": ret, "cost": cost,
                            "length": length, "replayed": int(bool(replayed)), "wall_s": self.wall()})
        self.bar.set_postfix(ep=episode, out=outcome, ret=f"{ret:.1f}")

    def finish(self) -> Dict:
        """Final evaluation (if the run ended between two), checkpoint, exports; the manifest."""
        st, cfg, out, name = self.st, self.cfg, self.out, self.name
        done = st["phase"] == "rl" and st["rl_steps"] >= self.steps
        if done and (st["rl_steps"] % int(cfg["eval_every"]) != 0):
            self.do_eval("final")
        self.save_ckpt()
        self.export(out / "weights" / f"{name}.last.pt", st["best"] or {})
        best = st["best"] or {}
        # the shipped file: the best validated actor (or the last one if none was evaluated)
        src = out / "weights" / (f"{name}.best.pt" if (out / "weights" / f"{name}.best.pt").is_file() else f"{name}.last.pt")
        data = src.read_bytes()
        atomic_write_bytes(out / "weights" / f"{name}.pt", data)
        man = read_manifest(src)
        man.update(file=f"{name}.pt", selected=src.name, expert_val=st.get("expert_eval"), complete=done,
                   total_env_steps=st["env_steps"], total_updates=st["updates"],
                   total_wall_s=round(self.wall(), 1), best_env_step=best.get("env_step"))
        man.update(self.extra_manifest)
        atomic_write_json(out / "weights" / f"{name}.json", man)
        plot_curves(out)
        return man

    extra_manifest: Dict = {}

    def close(self) -> None:
        self.bar.close()
        for c in (self.train_csv, self.upd_csv, self.eval_csv):
            c.close()
        self.env.close()


def _local_loop(run: _Run) -> None:
    """The learner steps one environment itself: act, step, store, update every update_every."""
    cfg, st, env, agent = run.cfg, run.st, run.env, run.agent
    steps = run.steps
    timing = {"workers": 0, "rl_frames": 0, "rl_updates": 0, "rl_wall_s": 0.0}    # RL phase, evaluations excluded
    t_rl = None
    o, info, cur = run.start_episode(env)
    ep_ret, ep_cost, ep_len = 0.0, 0.0, 0
    while True:
        if run.should_stop():
            break
        if st["phase"] == "bc":
            run.bc_phase()
            o, info, cur = run.start_episode(env)
            ep_ret, ep_cost, ep_len = 0.0, 0.0, 0
            continue
        if st["phase"] == "rl" and st["rl_steps"] >= steps:
            break
        if st["phase"] == "rl" and t_rl is None:
            t_rl, u_rl = time.perf_counter(), st["updates"]
        expert = np.asarray(info["expert_action"], np.float32)
        a = expert if st["phase"] == "demo" else agent.act(o)
        o2, r, c, te, tr, info = store_step(env, run.buf, o, a)
        run.demo.add(o, expert)
        st["env_steps"] += 1
        run.bar.update(1)
        ep_ret, ep_cost, ep_len = ep_ret + r, ep_cost + c, ep_len + 1
        o = o2
        if st["phase"] == "demo":
            st["demo_steps"] += 1
        else:
            st["rl_steps"] += 1
            timing["rl_frames"] += 1
            if st["rl_steps"] % int(cfg["update_every"]) == 0 and len(run.buf) >= agent.config.batch_size:
                run.update()
        if te or tr:
            run.episode_done(st["episodes"], cur[0], info.get("scenario"), info["outcome"], ep_ret, ep_cost, ep_len,
                             replayed=cur[1])
            st["episodes"] += 1
            o, info, cur = run.start_episode(env)
            ep_ret, ep_cost, ep_len = 0.0, 0.0, 0
        if st["phase"] == "demo" and st["demo_steps"] >= int(cfg["demo_steps"]):
            st["phase"] = "bc"
            continue
        if st["phase"] == "rl" and st["rl_steps"] % int(cfg["eval_every"]) == 0:
            timing["rl_wall_s"] += time.perf_counter() - t_rl
            timing["rl_updates"] += st["updates"] - u_rl
            run.do_eval("rl")
            t_rl, u_rl = time.perf_counter(), st["updates"]
            # the episode in progress was interrupted by the evaluation episodes: start a new one
            o, info, cur = run.start_episode(env)
            ep_ret, ep_cost, ep_len = 0.0, 0.0, 0
        run.maybe_ckpt()
    if t_rl is not None:
        timing["rl_wall_s"] += time.perf_counter() - t_rl
        timing["rl_updates"] += st["updates"] - u_rl
    w = timing["rl_wall_s"]
    timing["frames_per_s"] = timing["rl_frames"] / w if w > 0 else None
    timing["updates_per_s"] = timing["rl_updates"] / w if w > 0 else None
    run.extra_manifest = {"rollouts": timing}


def train(stage: str, scenario: str, steps: int, out: str, resume: bool = False, config: str = "default",
          overrides: Optional[Dict] = None, controller_weights: Optional[str] = None, progress: bool = True,
          max_wall_s: Optional[float] = None, workers: int = 0, ray_address: Optional[str] = None,
          command: Optional[str] = None) -> Dict:
    """Train one stage; returns the manifest dict of the exported weights (see module docstring).
    workers: 0 = the learner steps one environment itself; N >= 1 = N rollout workers on Ray
    (training.rollouts: a local cluster, or the one at ray_address) feed the learner.
    command: the command line that started the run, written into every manifest it exports."""
    import signal
    import threading

    run = _Run(stage, scenario, steps, out, resume, config, overrides, controller_weights, progress, max_wall_s,
               command)

    def _on_term(signum, frame):  # graceful kill: checkpoint + export, resumable with --resume
        run.stop = True

    old_handler = (signal.signal(signal.SIGTERM, _on_term)
                   if threading.current_thread() is threading.main_thread() else None)
    try:
        if workers and workers > 0:
            from .rollouts import ray_loop

            ray_loop(run, int(workers), ray_address)
        else:
            _local_loop(run)
        return run.finish()
    finally:
        if old_handler is not None:
            signal.signal(signal.SIGTERM, old_handler)
        run.close()
