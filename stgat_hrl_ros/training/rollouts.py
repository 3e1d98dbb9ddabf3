"""Rollouts that scale out on Ray: N workers step their own environments and feed one learner.

Each worker (a Ray actor on one CPU) holds its own stage environment, built by the same
`make_stage_env` as the learner's, so the perception, prediction (ST-GAT) and c_t of every frame
run in the worker, and a copy of the actor. A round: every worker steps its share of the frames
the phase still needs (at most `round_steps` each) with the actor weights it was sent, and
returns the transitions, the expert's action at each state (the BC labels) and the episodes it
finished. The learner adds them to its buffers, performs the updates those frames call for (one
per `update_every` RL frames, `updates_per` each: the local loop's update-to-data ratio) and
evaluates / checkpoints on the local loop's schedule.

Weights: the actor's state dict is put in the object store once per round. The next round is
started before the learner's updates of the current one, so the workers act with the policy one
round old (the price of keeping learner and workers busy at once); `round_steps` bounds the lag.

Seeds: worker i of N runs the run's episodes i, i + N, i + 2N, ...; episode e uses the seed and
scenario training.scenario_replay chooses for it (fresh: seed_base + e and scenario e mod the number
of scenarios), as episode e of the local loop does, from the pool as the learner held it when the
round was sent. The
workers' positions are checkpointed (state["worker_episodes"]): a resumed run starts each worker
at its next episode (an episode in progress at a kill is dropped, as in the local loop). The
workers' action noise is seeded per worker; it is not restored on resume.
"""
from __future__ import annotations

import os
import time
from typing import Dict, List, Optional

import numpy as np

from .scenario_replay import choose, replay_config

ROUND_STEPS = 50      # [frames] per worker and round (default of cfg["round_steps"])
_ROWS = ("obs", "act", "reward", "cost", "next_obs", "done", "expert")   # the replay buffer's fields + the BC label


class RolloutWorker:
    """One worker's environment and actor (wrapped with ray.remote by ray_loop)."""

    def __init__(self, stage: str, cfg: Dict, scenarios, controller_weights: Optional[str], index: int, n: int,
                 position: int, obs_dim: int, act_dim: int):
        os.environ.setdefault("OMP_NUM_THREADS", "1")
        import torch

        from ..core.rl.sac import Actor
        from .loop import make_stage_env

        torch.set_num_threads(1)
        torch.manual_seed(int(cfg["seed"]) * 1009 + index + 1)
        self.torch = torch
        self.env = make_stage_env(stage, cfg, scenarios, controller_weights)
        self.scenarios = tuple(scenarios)
        self.obs_dim, self.act_dim = int(obs_dim), int(act_dim)
        self.actor = Actor(obs_dim, act_dim, tuple(int(h) for h in cfg["sac"]["hidden"]))
        self.index, self.n, self.k = int(index), int(n), int(position)
        self.replay = replay_config(cfg)
        self.pool: List = []
        self.obs = None

    def _reset(self) -> None:
        self.episode = self.index + self.k * self.n
        self.seed, scenario, self.replayed = choose(self.replay, self.episode, self.pool, self.scenarios)
        self.obs, self.info = self.env.reset(seed=self.seed, options={"scenario": scenario})
        self.ret, self.cost, self.length = 0.0, 0.0, 0

    def rollout(self, actor_state, n_steps: int, expert_only: bool, pool: Optional[List] = None) -> Dict:
        """Step n_steps frames (the expert's actions, or the actor's samples); the transitions and
        the episodes finished. pool: the learner's scenario-replay pool (None: replay off)."""
        from ..core.rl.replay import ReplayBuffer
        from .loop import store_step

        torch = self.torch
        t0 = time.perf_counter()
        if actor_state is not None:
            self.actor.load_state_dict(actor_state)
        self.pool = list(pool or [])
        if self.obs is None:
            self._reset()
        n_steps = int(n_steps)
        buf = ReplayBuffer(self.obs_dim, self.act_dim, max(1, n_steps))
        experts: List[np.ndarray] = []
        episodes = []
        for _ in range(n_steps):
            expert = np.asarray(self.info["expert_action"], np.float32)
            if expert_only:
                a = expert
            else:
                with torch.no_grad():
                    a = self.actor.sample(torch.from_numpy(np.asarray(self.obs, np.float32))[None])[0][0].numpy()
            o2, r, c, te, tr, info = store_step(self.env, buf, self.obs, a)     # the loops' one transition step
            experts.append(expert)
            self.ret, self.cost, self.length = self.ret + r, self.cost + c, self.length + 1
            self.obs, self.info = o2, info
            if te or tr:
                episodes.append({"episode": self.episode, "seed": self.seed, "scenario": info.get("scenario"),
                                 "outcome": info["outcome"], "return": self.ret, "cost": self.cost,
                                 "length": self.length, "replayed": self.replayed})
                self.k += 1
                self._reset()
        arrays = {k: getattr(buf, k)[:len(buf)] for k in _ROWS[:-1]}
        arrays["expert"] = np.asarray(experts, np.float32).reshape(len(buf), self.act_dim)
        return {"arrays": arrays, "episodes": episodes, "position": self.k, "busy_s": time.perf_counter() - t0}

    def close(self) -> None:
        self.env.close()


def _split(total: int, n: int, cap: int) -> List[int]:
    """`total` frames over n workers, at most `cap` each, as even as possible."""
    total = min(int(total), n * cap)
    return [total // n + (1 if i < total % n else 0) for i in range(n)]


def ray_loop(run, n_workers: int, address: Optional[str] = None) -> None:
    """Drive `run` (training.loop._Run) with n_workers rollout workers on Ray (module docstring)."""
    from ..scaleout import init_ray

    if n_workers < 1:
        raise ValueError(f"workers must be >= 1, got {n_workers}")
    cfg, st = run.cfg, run.st
    pos = list(st.get("worker_episodes") or [0] * n_workers)
    if len(pos) != n_workers:
        raise ValueError(f"the checkpoint was written by {len(pos)} rollout workers; resume it with --workers {len(pos)} "
                         "(the seed schedule of each worker depends on the worker count)")
    ray = init_ray(address, num_cpus=None if address else n_workers)
    cpus = ray.cluster_resources().get("CPU", 0)
    if cpus < n_workers:     # the actors would wait for CPUs forever
        raise ValueError(f"the Ray cluster has {cpus:g} CPUs for {n_workers} rollout workers (one each): "
                         "fewer workers, or a cluster with more CPUs")
    remote = ray.remote(num_cpus=1)(RolloutWorker)
    workers = [remote.remote(run.stage, cfg, run.scen, run.controller_weights, i, n_workers, pos[i], run.obs_dim,
                             run.act_dim) for i in range(n_workers)]
    cap = int(cfg.get("round_steps") or ROUND_STEPS)
    ue, ee, batch = int(cfg["update_every"]), int(cfg["eval_every"]), run.agent.config.batch_size
    timing = {"workers": n_workers, "round_steps": cap, "rounds": 0, "learner_wait_s": 0.0, "learner_update_s": 0.0,
              "worker_busy_s": [0.0] * n_workers, "rl_frames": 0, "rl_updates": 0, "rl_wall_s": 0.0}

    def submit():
        expert_only = st["phase"] == "demo"
        left = (int(cfg["demo_steps"]) - st["demo_steps"]) if expert_only else (run.steps - st["rl_steps"])
        counts = _split(max(left, 0), n_workers, cap)
        state = None if expert_only else ray.put({k: v.detach().cpu() for k, v in run.agent.actor.state_dict().items()})
        pool = run.replay.snapshot()
        return [w.rollout.remote(state, c, expert_only, pool) for w, c in zip(workers, counts)], expert_only

    pending = None
    try:
        while True:
            if run.should_stop():
                break
            if st["phase"] == "bc":
                run.bc_phase()
                continue
            if st["phase"] == "rl" and st["rl_steps"] >= run.steps:
                break
            if pending is None:
                pending = submit()
            refs, expert_only = pending
            t0 = time.perf_counter()
            results = ray.get(refs)
            t_wait = time.perf_counter() - t0
            pending = None
            rl_before = st["rl_steps"]
            for i, res in enumerate(results):
                arr = res["arrays"]
                n = len(arr["obs"])
                if n:
                    run.buf.add(arr["obs"], arr["act"], arr["reward"], arr["cost"], arr["next_obs"], arr["done"])
                    for o, e in zip(arr["obs"], arr["expert"]):
                        run.demo.add(o, e)
                st["env_steps"] += n
                st["demo_steps" if expert_only else "rl_steps"] += n
                run.bar.update(n)
                for ep in res["episodes"]:
                    run.episode_done(ep["episode"], ep["seed"], ep["scenario"], ep["outcome"], ep["return"],
                                     ep["cost"], ep["length"], phase="demo" if expert_only else "rl",
                                     replayed=ep["replayed"])
                    st["episodes"] += 1
                pos[i] = res["position"]
                if not expert_only:
                    timing["worker_busy_s"][i] += res["busy_s"]
            st["worker_episodes"] = list(pos)
            timing["rounds"] += 1
            if expert_only:
                if st["demo_steps"] >= int(cfg["demo_steps"]):
                    st["phase"] = "bc"
                run.maybe_ckpt()
                continue
            frames = st["rl_steps"] - rl_before
            t1 = time.perf_counter()
            if st["rl_steps"] < run.steps:
                pending = submit()          # the workers step the next round while the learner updates
            n_upd = st["rl_steps"] // ue - rl_before // ue
            u0 = st["updates"]
            for _ in range(n_upd):
                if len(run.buf) >= batch:
                    run.update()
            t_upd = time.perf_counter() - t1
            timing["learner_wait_s"] += t_wait
            timing["learner_update_s"] += t_upd
            timing["rl_frames"] += frames
            timing["rl_updates"] += st["updates"] - u0
            timing["rl_wall_s"] += t_wait + t_upd
            if st["rl_steps"] // ee > rl_before // ee:
                run.do_eval("rl")
            run.maybe_ckpt()
    finally:
        for w in workers:
            ray.kill(w)
    t = timing
    t["frames_per_s"] = t["rl_frames"] / t["rl_wall_s"] if t["rl_wall_s"] > 0 else None
    t["updates_per_s"] = t["rl_updates"] / t["rl_wall_s"] if t["rl_wall_s"] > 0 else None
    t["learner_idle_share"] = t["learner_wait_s"] / t["rl_wall_s"] if t["rl_wall_s"] > 0 else None
    run.extra_manifest = {"rollouts": t}


# the benchmark's run: the shipped controller recipe's update-to-data ratio (controller_v2: one update
# per 4 frames), c_t and risk from ST-GAT as shipped, short demo / BC phases, no evaluation in between
BENCH_OVERRIDES = {"demo_steps": 400, "bc_updates": 100, "critic_warmup_updates": 100, "eval_every": 10 ** 9,
                   "eval_episodes": 1, "checkpoint_every_s": 0, "context": "stgat", "prediction": "stgat"}


def bench_train(workers: List[int], steps: int = 2000, config: str = "controller_v2", out_dir: Optional[str] = None,
                ray_address: Optional[str] = None, stgat_weights: Optional[str] = None) -> Dict:
    """RL-phase frames/s, updates/s and learner idle share of the controller stage for each worker
    count (0 = the local loop, the baseline), the same run otherwise, in this process."""
    import tempfile
    from pathlib import Path

    from ..config import STGAT_CONTEXT_WEIGHTS
    from .loop import train

    over = dict(BENCH_OVERRIDES, stgat_weights=str(stgat_weights or STGAT_CONTEXT_WEIGHTS))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for w in workers:
            man = train("controller", "both", steps, str(Path(out_dir or tmp) / f"workers{w}"), config=config,
                        overrides=over, progress=False, workers=w, ray_address=ray_address)
            rows.append(dict(man["rollouts"], workers=w))
            if w and not ray_address:       # the next count gets its own local cluster of that many CPUs
                import ray

                ray.shutdown()
    base = next((r for r in rows if r["workers"] == 0), None)
    for r in rows:
        r["frames_ratio_to_local"] = (r["frames_per_s"] / base["frames_per_s"]
                                      if base and base["frames_per_s"] and r["frames_per_s"] else None)
    return {"stage": "controller", "config": config, "overrides": over, "rl_steps": steps, "cpus": os.cpu_count(),
            "rows": rows}
