"""The package's one weights format and its one loader (learned policies, the ST-GAT, and learner
checkpoints).

A weights file is a torch file loaded with weights_only=True (tensors and plain Python types only,
no pickled code) holding one dict:

    {"format": "stgat_hrl_ros.weights/1",
     "kind":   "policy" | "stgat" | "sac-checkpoint" | "stgat-checkpoint",
     "state":  {name: state dict},      # e.g. {"actor": ...}, {"model": ...}
     "config": {...},                   # plain types: what to build before load_state_dict
     "meta":   "<JSON object>"}         # provenance the loaders check (stage, context, stgat_sha256, ...)

written by `write_weights` (atomically; returns the file's sha256) and read by `read_weights`,
which hashes the bytes it loads, checks them against the JSON manifest beside the file (same
name, .json) when there is one (or when one is required), refuses anything that is not this format
of the expected kind, and checks `expect` against the meta. `write_manifest` writes that manifest:
{format, kind, file, sha256, **fields} -- the caller's fields are the config, seeds, metrics and
history of the run that produced the file. Kinds:

    policy            a SAC / WCSAC actor for inference (core.rl.sac.Actor): config {obs_dim,
                      act_dim, hidden}, state {"actor"}; `save_policy` / `PolicyNet`
    stgat             the ST-GAT predictor: config = STGATConfig, state {"model"};
                      core.prediction.stgat.save_weights / load_weights
    sac-checkpoint    a learner's resume state (core.rl.sac.SAC.save / load, load_checkpoint):
                      config {algo, obs_dim, act_dim, agent: SACConfig / WCSACConfig}, state
                      {"modules", "optimizers", "tensors"} (actor, critics, targets, their
                      optimiser moments, alpha / kappa); no manifest, read only to resume
    stgat-checkpoint  train_predictor's resume state (training.stgat): config = STGATConfig, state
                      {"model", "opt", "best_state"}, meta {epoch, best, bad, history}; no manifest

Checkpoints share the container (one loader, the same weights_only and format checks) but are a
separate kind: they hold optimiser state for resuming a run and are never loaded for inference,
so an inference loader asked for "policy" or "stgat" refuses them by kind.

Files written before this format (read-only, through the same loader): "stgat_hrl_ros.hrl/1"
policies {format, obs_dim, act_dim, hidden, actor, meta} and "stgat_hrl_ros.stgat/1" ST-GATs
{format, config, state_dict, extra}; SAC checkpoints {algo, obs_dim, act_dim, config, modules,
optimizers, tensors} and ST-GAT .ckpt files {config, model, opt, epoch, best, bad, best_state,
history} without a format tag. The shipped files in weights/ are of the first two: they stay as
they are because their sha256 is recorded elsewhere (a planner's meta records the ST-GAT's and the
controller's sha256, the evaluation records and docs cite them), so re-encoding them would
change every one of those; the tensors they load are the same either way.
"""
from __future__ import annotations

import hashlib
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, Optional, Sequence

import numpy as np

WEIGHTS_FORMAT = "stgat_hrl_ros.weights/1"
KINDS = ("policy", "stgat", "sac-checkpoint", "stgat-checkpoint")
_KIND_NAMES = {"policy": "a policy (actor)", "stgat": "an ST-GAT", "sac-checkpoint": "an SAC/WCSAC checkpoint",
               "stgat-checkpoint": "an ST-GAT training checkpoint"}
# the formats read for files written before WEIGHTS_FORMAT (see the module docstring)
LEGACY_POLICY_FORMAT = "stgat_hrl_ros.hrl/1"
LEGACY_STGAT_FORMAT = "stgat_hrl_ros.stgat/1"


class WeightsError(RuntimeError):
    """A weights file that is missing, corrupt, of another format or kind, does not match its
    manifest, or does not match its use."""


HRLWeightsError = WeightsError      # the learned drivers' name for it


class CheckpointError(WeightsError):
    """A checkpoint file is unreadable, truncated, or does not match the learner it is loaded into."""


@dataclass
class WeightsFile:
    """A loaded weights file: what read_weights checked and returns."""
    path: Path
    sha256: str
    kind: str
    state: Dict
    config: Dict
    meta: Dict = field(default_factory=dict)
    manifest: Optional[Dict] = None        # the JSON beside the file, when it was read


# ------------------------------------------------------------------------------------ writing
def _detached(state):
    """Tensors detached, on the CPU and cloned (nested dicts / lists of a state dict kept)."""
    if hasattr(state, "detach"):
        return state.detach().cpu().clone()
    if isinstance(state, dict):
        return {k: _detached(v) for k, v in state.items()}
    if isinstance(state, (list, tuple)):
        return type(state)(_detached(v) for v in state)
    return state


def write_weights(path, kind: str, state: Dict, config: Dict, meta: Optional[Dict] = None) -> str:
    """Write a weights file of `kind` (atomically); returns its sha256."""
    import torch

    from .files import atomic_write_bytes

    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    blob = {"format": WEIGHTS_FORMAT, "kind": kind, "state": _detached(dict(state)), "config": dict(config),
            "meta": json.dumps(meta or {}, sort_keys=True)}
    buf = io.BytesIO()
    torch.save(blob, buf)
    data = buf.getvalue()
    atomic_write_bytes(path, data)
    return hashlib.sha256(data).hexdigest()


def write_manifest(path, sha256: str, kind: str, **fields) -> Dict:
    """Write the JSON manifest beside weights file `path`: {format, kind, file, sha256, **fields}
    (fields: config, seeds, metrics, ...); returns it."""
    from .files import atomic_write_json

    path = Path(path)
    man = {"format": WEIGHTS_FORMAT, "kind": kind, "file": path.name, "sha256": sha256, **fields}
    atomic_write_json(path.with_suffix(".json"), man)
    return man


# ------------------------------------------------------------------------------------ reading
def _legacy_policy(b: Dict) -> tuple:
    return ("policy", {"actor": b["actor"]},
            {"obs_dim": int(b["obs_dim"]), "act_dim": int(b["act_dim"]), "hidden": list(b["hidden"])},
            json.loads(b.get("meta") or "{}"))


def _legacy_stgat(b: Dict) -> tuple:
    return "stgat", {"model": b["state_dict"]}, dict(b["config"]), json.loads(b.get("extra") or "{}")


def _legacy_sac_checkpoint(b: Dict) -> tuple:
    return ("sac-checkpoint", {k: b.get(k, {}) for k in ("modules", "optimizers", "tensors")},
            {"algo": b["algo"], "obs_dim": b["obs_dim"], "act_dim": b["act_dim"], "agent": b["config"]}, {})


def _legacy_stgat_checkpoint(b: Dict) -> tuple:
    state = {"model": b["model"], "opt": b["opt"]}
    if b.get("best_state") is not None:
        state["best_state"] = b["best_state"]
    return ("stgat-checkpoint", state, dict(b["config"]),
            {"epoch": int(b["epoch"]), "best": float(b["best"]), "bad": int(b["bad"]),
             "history": json.loads(b["history"])})


def _legacy(blob: Dict) -> Optional[Callable[[Dict], tuple]]:
    """The reader of a file written before WEIGHTS_FORMAT, None when `blob` is none of them."""
    fmt = blob.get("format")
    if fmt == LEGACY_POLICY_FORMAT:
        return _legacy_policy
    if fmt == LEGACY_STGAT_FORMAT:
        return _legacy_stgat
    if fmt is None and {"algo", "obs_dim", "act_dim", "config", "modules"} <= set(blob):
        return _legacy_sac_checkpoint
    if fmt is None and {"config", "model", "opt", "epoch", "best", "bad", "history"} <= set(blob):
        return _legacy_stgat_checkpoint
    return None


def policy_file_stem(stage: str, context: str, scenario: str) -> str:
    """The name (no suffix) of a trained stage's weights file: hrl_<stage>_<context>_<scenario>,
    as training writes it and the policies look it up (scenario `both`: trained on both)."""
    return f"hrl_{stage}_{context}_{scenario}"


def read_manifest(path) -> Dict:
    """The JSON manifest beside weights file `path`; WeightsError naming it when it is missing or
    not JSON."""
    return _manifest_dict(Path(path), None, True)


def _manifest_dict(path: Path, manifest, required: bool) -> Optional[Dict]:
    if isinstance(manifest, dict):
        return manifest
    mpath = Path(manifest) if manifest is not None else path.with_suffix(".json")
    if not mpath.is_file():
        if required:
            raise WeightsError(f"manifest for {path.name} not found: {mpath}")
        return None
    try:
        return json.loads(mpath.read_text())
    except (OSError, ValueError) as exc:
        raise WeightsError(f"manifest {mpath} is not valid JSON: {exc}") from exc


def read_weights(path, kind: str, expect: Optional[Dict] = None, manifest=None, check_manifest: bool = True,
                 require_manifest: bool = False, what: Optional[str] = None) -> WeightsFile:
    """Load the weights file `path` of `kind` (the formats of the module docstring).

    manifest: a path or dict with the expected sha256 (default: the JSON beside the file, checked
    when it exists; require_manifest: it must). expect: meta values the file must have (e.g.
    {"stage": "planner"}). what: how the messages name the file (default from the kind).
    Raises WeightsError for a missing, corrupt, foreign or mismatching file."""
    import torch

    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    what = what or f"{_KIND_NAMES[kind].split(' ', 1)[1]} weights"
    path = Path(path)
    if not path.is_file():
        raise WeightsError(f"{what} not found: {path}")
    data = path.read_bytes()
    sha = hashlib.sha256(data).hexdigest()
    man = _manifest_dict(path, manifest, require_manifest) if check_manifest else None
    if man is not None and man.get("sha256") != sha:
        raise WeightsError(f"sha256 of {path} is {sha[:16]}..., its manifest expects {str(man.get('sha256'))[:16]}...: "
                           "the file is corrupt or not the one the manifest describes")
    try:
        blob = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except Exception as exc:  # pickle errors, zip errors, disallowed globals ...
        raise WeightsError(f"{path} is not a loadable weights file ({type(exc).__name__}: {exc})") from exc
    got = blob.get("format") if isinstance(blob, dict) else type(blob).__name__
    try:
        if isinstance(blob, dict) and got == WEIGHTS_FORMAT:
            parts = (blob["kind"], dict(blob["state"]), dict(blob["config"]), json.loads(blob.get("meta") or "{}"))
        elif isinstance(blob, dict) and _legacy(blob) is not None:
            parts = _legacy(blob)(blob)
        else:
            parts = None
    except (KeyError, TypeError, ValueError) as exc:
        raise WeightsError(f"{path} is a damaged weights file ({type(exc).__name__}: {exc})") from exc
    if parts is None or parts[0] != kind:
        have = f"kind {parts[0]!r}" if parts else f"format {got!r}"
        raise WeightsError(f"{path} is not {_KIND_NAMES[kind]} weights file ({have}, want {WEIGHTS_FORMAT!r} "
                           f"kind {kind!r})")
    wf = WeightsFile(path, sha, *parts, manifest=man)
    for key, val in (expect or {}).items():
        if wf.meta.get(key) != val:
            raise WeightsError(f"{path}: {key} is {wf.meta.get(key)!r}, expected {val!r}")
    return wf


# ------------------------------------------------------------------------------------ policies
def save_policy(path, actor_state: Dict, obs_dim: int, act_dim: int, hidden: Sequence[int], meta: Dict,
                critic_state: Optional[Dict] = None, n_critics: int = 0) -> str:
    """Write a policy weights file (kind "policy"): the actor, and optionally the critic ensemble it was
    trained with (`critic_state`, `n_critics` members: Q_reward,1..2 then the safety critics), so what
    the critics predict can be checked from the shipped file (CriticNet). Returns its sha256."""
    state = {"actor": actor_state}
    config = {"obs_dim": int(obs_dim), "act_dim": int(act_dim), "hidden": [int(h) for h in hidden]}
    if critic_state is not None:
        state["critic"] = critic_state
        config["n_critics"] = int(n_critics)
    return write_weights(path, "policy", state, config, meta)


def _loaded(module, wf: WeightsFile, key: str):
    """`module` with the state dict wf.state[key] loaded, in eval mode; WeightsError naming the file
    and the part when they do not match."""
    try:
        module.load_state_dict(wf.state[key])
    except (RuntimeError, KeyError) as exc:
        raise WeightsError(f"{wf.path}: {key} weights do not match ({exc})") from exc
    return module.eval()


class PolicyNet:
    """Deterministic actor a = tanh(mu(s)) loaded from a policy weights file, for inference.
    expect: meta values the file must have; the manifest beside it is checked when it exists."""

    def __init__(self, path, expect: Optional[Dict] = None, check_manifest: bool = True):
        import torch

        from .rl.sac import Actor

        try:
            wf = read_weights(path, "policy", expect=expect, check_manifest=check_manifest,
                              what="hierarchical-policy weights")
        except WeightsError as exc:
            if "not found" in str(exc):
                raise WeightsError(f"{exc} (train them with `stgat-hrl train`)") from exc
            raise
        self.path, self.sha256, self.meta = wf.path, wf.sha256, wf.meta
        self.obs_dim, self.act_dim = int(wf.config["obs_dim"]), int(wf.config["act_dim"])
        self.actor = _loaded(Actor(self.obs_dim, self.act_dim, tuple(wf.config["hidden"])), wf, "actor")
        self._torch = torch

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, np.float32)
        if obs.shape != (self.obs_dim,):
            raise ValueError(f"policy expects obs ({self.obs_dim},), got {obs.shape}")
        with self._torch.inference_mode():
            mean, _ = self.actor(self._torch.from_numpy(obs)[None])
            return self._torch.tanh(mean)[0].numpy().astype(np.float64)


class CriticNet:
    """The critic ensemble shipped in a policy weights file (save_policy's `critic_state`):
    `q(obs, act)` -> (n_critics,) with members 0-1 Q_reward,1..2 and 2.. the safety critics (WCSAC
    hinge: Q_safe,1..2, in the units of the training cost, discounted). WeightsError when the file has none."""

    def __init__(self, path, check_manifest: bool = True):
        import torch

        from .rl.sac import QEnsemble

        wf = read_weights(path, "policy", check_manifest=check_manifest, what="hierarchical-policy weights")
        if "critic" not in wf.state:
            raise WeightsError(f"{path}: no critics in this file (written without them; retrain to ship them)")
        self.path, self.sha256, self.meta = wf.path, wf.sha256, wf.meta
        self.obs_dim, self.act_dim = int(wf.config["obs_dim"]), int(wf.config["act_dim"])
        self.n = int(wf.config["n_critics"])
        self.net = _loaded(QEnsemble(self.n, self.obs_dim + self.act_dim, tuple(wf.config["hidden"])), wf, "critic")
        self._torch = torch

    def q(self, obs: np.ndarray, act: np.ndarray) -> np.ndarray:
        """All members at a batch (B, obs_dim) x (B, act_dim) -> (n, B), or one state -> (n,)."""
        obs, act = np.asarray(obs, np.float32), np.asarray(act, np.float32)
        one = obs.ndim == 1
        with self._torch.inference_mode():
            out = self.net(self._torch.from_numpy(np.atleast_2d(obs)), self._torch.from_numpy(np.atleast_2d(act)))
        out = out.numpy().astype(np.float64)
        return out[:, 0] if one else out
