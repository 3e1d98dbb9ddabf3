"""The learned policies' weight files: actor state dict + dims + manifest (sha256), loaded weights_only."""
from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path
from typing import Dict, Optional, Sequence

import numpy as np

HRL_FORMAT = "stgat_hrl_ros.hrl/1"


class HRLWeightsError(RuntimeError):
    """A hierarchical-policy weights file is missing, corrupt, or does not match its use."""


# ------------------------------------------------------------------------------------ weights
def save_policy(path, actor_state: Dict, obs_dim: int, act_dim: int, hidden: Sequence[int], meta: Dict) -> str:
    """Write a policy weights file (actor only); returns its sha256."""
    import torch

    from .files import atomic_write_bytes

    blob = {"format": HRL_FORMAT, "obs_dim": int(obs_dim), "act_dim": int(act_dim),
            "hidden": [int(h) for h in hidden],
            "actor": {k: v.detach().cpu().clone() for k, v in actor_state.items()},
            "meta": json.dumps(meta, sort_keys=True)}
    buf = io.BytesIO()
    torch.save(blob, buf)
    data = buf.getvalue()
    atomic_write_bytes(path, data)
    return hashlib.sha256(data).hexdigest()


class PolicyNet:
    """Deterministic actor a = tanh(mu(s)) loaded from a weights file, for inference."""

    def __init__(self, path, expect: Optional[Dict] = None, check_manifest: bool = True):
        import torch

        from .rl.sac import Actor

        path = Path(path)
        if not path.is_file():
            raise HRLWeightsError(f"hierarchical-policy weights not found: {path} "
                                  f"(train them with `stgat-hrl train`)")
        data = path.read_bytes()
        self.sha256 = hashlib.sha256(data).hexdigest()
        mpath = path.with_suffix(".json")
        if check_manifest and mpath.is_file():
            want = json.loads(mpath.read_text()).get("sha256")
            if want != self.sha256:
                raise HRLWeightsError(f"sha256 of {path} does not match its manifest {mpath}")
        try:
            blob = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
        except Exception as exc:
            raise HRLWeightsError(f"{path} is not a loadable weights file ({type(exc).__name__}: {exc})") from exc
        if not isinstance(blob, dict) or blob.get("format") != HRL_FORMAT:
            raise HRLWeightsError(f"{path} is not a {HRL_FORMAT} weights file")
        self.meta = json.loads(blob["meta"])
        for key, val in (expect or {}).items():
            if self.meta.get(key) != val:
                raise HRLWeightsError(f"{path}: {key} is {self.meta.get(key)!r}, expected {val!r}")
        self.obs_dim, self.act_dim = int(blob["obs_dim"]), int(blob["act_dim"])
        self.actor = Actor(self.obs_dim, self.act_dim, tuple(blob["hidden"]))
        try:
            self.actor.load_state_dict(blob["actor"])
        except RuntimeError as exc:
            raise HRLWeightsError(f"{path}: actor weights do not match ({exc})") from exc
        self.actor.eval()
        self._torch = torch

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, np.float32)
        if obs.shape != (self.obs_dim,):
            raise ValueError(f"policy expects obs ({self.obs_dim},), got {obs.shape}")
        with self._torch.inference_mode():
            mean, _ = self.actor(self._torch.from_numpy(obs)[None])
            return self._torch.tanh(mean)[0].numpy().astype(np.float64)
