"""Ring replay buffer for SAC / WCSAC: (obs, act, reward, cost, next_obs, done) in numpy.

Storage is float32 numpy; `sample()` draws indices from the buffer's own seeded generator and
returns torch tensors, so a run is reproducible from (seed, transitions). `save()` / `load()`
write one `.npz` atomically (contents + write position + generator state) for resume after a kill.

`done` means *termination* (no bootstrap: collision, goal, fall). A time-limit truncation must be
stored with done=0 so the critics keep bootstrapping through it.
"""
from __future__ import annotations

import io
import json
import os
from typing import NamedTuple, Optional, Union

import numpy as np
import torch

from stgat_hrl_ros.core.files import atomic_write_bytes

_FIELDS = ("obs", "act", "reward", "cost", "next_obs", "done")


class Batch(NamedTuple):
    """One minibatch of transitions, float32 torch tensors, first dim = batch size B."""

    obs: torch.Tensor       # (B, obs_dim)
    act: torch.Tensor       # (B, act_dim) in the policy's [-1, 1] action space
    reward: torch.Tensor    # (B,)
    cost: torch.Tensor      # (B,) safety cost (0 for unconstrained tasks)
    next_obs: torch.Tensor  # (B, obs_dim)
    done: torch.Tensor      # (B,) 1.0 where the episode terminated (no bootstrap)


class ReplayBuffer:
    """Fixed-capacity FIFO ring of transitions with seeded uniform sampling."""

    def __init__(self, obs_dim: int, act_dim: int, capacity: int = 1_000_000, seed: int = 0) -> None:
        if obs_dim <= 0 or act_dim <= 0 or capacity <= 0:
            raise ValueError(f"obs_dim, act_dim, capacity must be > 0, got {obs_dim}, {act_dim}, {capacity}")
        self.obs_dim, self.act_dim, self.capacity = int(obs_dim), int(act_dim), int(capacity)
        self.obs = np.zeros((capacity, obs_dim), np.float32)
        self.act = np.zeros((capacity, act_dim), np.float32)
        self.reward = np.zeros(capacity, np.float32)
        self.cost = np.zeros(capacity, np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), np.float32)
        self.done = np.zeros(capacity, np.float32)
        self.pos = 0      # next write index
        self.size = 0     # number of valid rows
        self.rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return self.size

    def add(self, obs, act, reward, cost, next_obs, done) -> None:
        """Store one transition, or a batch of them when obs is 2-D (vectorised envs)."""
        obs = np.asarray(obs, np.float32)
        if obs.ndim == 1:
            n = 1
            rows = [obs[None], np.asarray(act, np.float32).reshape(1, -1), np.float32(reward),
                    np.float32(cost), np.asarray(next_obs, np.float32)[None], np.float32(done)]
        else:
            n = obs.shape[0]
            rows = [obs, np.asarray(act, np.float32).reshape(n, -1), np.asarray(reward, np.float32).reshape(n),
                    np.asarray(cost, np.float32).reshape(n), np.asarray(next_obs, np.float32).reshape(n, -1),
                    np.asarray(done, np.float32).reshape(n)]
        if n > self.capacity:
            raise ValueError(f"batch of {n} transitions exceeds capacity {self.capacity}")
        idx = (self.pos + np.arange(n)) % self.capacity
        for name, value in zip(_FIELDS, rows):
            getattr(self, name)[idx] = value
        self.pos = int((self.pos + n) % self.capacity)
        self.size = int(min(self.size + n, self.capacity))

    def sample(self, batch_size: int, device: Union[str, torch.device] = "cpu") -> Batch:
        """Uniform sample with replacement from the stored transitions."""
        if self.size == 0:
            raise RuntimeError("cannot sample from an empty replay buffer")
        idx = self.rng.integers(0, self.size, size=batch_size)
        return Batch(*(torch.from_numpy(getattr(self, name)[idx]).to(device) for name in _FIELDS))

    # ---- persistence --------------------------------------------------------------------------
    def save(self, path: Union[str, os.PathLike]) -> None:
        """Write contents, position and generator state to `path` (.npz) atomically."""
        n = self.size
        arrays = {name: getattr(self, name)[:n] for name in _FIELDS}
        meta = {"obs_dim": self.obs_dim, "act_dim": self.act_dim, "capacity": self.capacity,
                "pos": self.pos, "size": self.size, "rng": self.rng.bit_generator.state}
        buf = io.BytesIO()
        np.savez(buf, meta=np.array(json.dumps(meta)), **arrays)
        atomic_write_bytes(path, buf.getvalue())

    @classmethod
    def load(cls, path: Union[str, os.PathLike], capacity: Optional[int] = None) -> "ReplayBuffer":
        """Rebuild a buffer written by `save()`. Raises ValueError on a corrupt or foreign file."""
        try:
            with np.load(path, allow_pickle=False) as data:
                meta = json.loads(str(data["meta"]))
                arrays = {name: data[name] for name in _FIELDS}
        except (OSError, KeyError, ValueError, json.JSONDecodeError) as exc:
            raise ValueError(f"replay buffer file {os.fspath(path)!r} is corrupt or not a replay buffer: {exc}") from exc
        cap = int(capacity or meta["capacity"])
        if meta["size"] > cap:
            raise ValueError(f"replay buffer file holds {meta['size']} transitions > capacity {cap}")
        buf = cls(meta["obs_dim"], meta["act_dim"], cap)
        n = int(meta["size"])
        for name in _FIELDS:
            if arrays[name].shape[0] != n or arrays[name].shape[1:] != getattr(buf, name).shape[1:]:
                raise ValueError(f"replay buffer file {os.fspath(path)!r}: field {name!r} has shape "
                                 f"{arrays[name].shape}, expected ({n}, ...) matching obs/act dims")
            getattr(buf, name)[:n] = arrays[name]
        buf.size = n
        buf.pos = int(meta["pos"]) if cap == meta["capacity"] else n % cap
        buf.rng.bit_generator.state = meta["rng"]
        return buf
