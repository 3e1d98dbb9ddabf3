"""Training configuration: params/hrl_training.yaml `common` merged with one named config.

A config may name another in `extends:` (one name): it is the other config with its own keys merged
on top, so that a recipe states only what it changes (nested dicts merge key by key).
"""
from __future__ import annotations

import copy
from pathlib import Path
from typing import Any, Dict, Optional

import yaml

from ..config import params_file


def _merge(base: Dict[str, Any], over: Dict[str, Any]) -> Dict[str, Any]:
    out = copy.deepcopy(base)
    for k, v in (over or {}).items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _resolve(configs: Dict[str, Any], name: str, chain: tuple = ()) -> Dict[str, Any]:
    """`name`'s own keys merged over the config it extends (recursively); the chain names a cycle."""
    if name in chain:
        raise ValueError(f"training config {chain[0]!r} extends itself: {' -> '.join(chain + (name,))}")
    if name not in configs:
        what = f"{chain[-1]!r} extends unknown config {name!r}" if chain else f"unknown training config {name!r}"
        raise ValueError(f"{what}; available: {sorted(configs)}")
    own = dict(configs[name] or {})
    parent = own.pop("extends", None)
    if parent is None:
        return own
    if not isinstance(parent, str):
        raise ValueError(f"training config {name!r}: extends must name one config, got {parent!r}")
    return _merge(_resolve(configs, parent, chain + (name,)), own)


def load_config(name: str = "default", path: Optional[str] = None, overrides: Optional[Dict] = None) -> Dict:
    """The merged configuration dict for `name` (smoke | default | any key under `configs`)."""
    data = yaml.safe_load(Path(path or params_file("hrl_training.yaml")).read_text())
    configs = data.get("configs", {})
    cfg = _merge(data["common"], _resolve(configs, name))
    cfg = _merge(cfg, overrides or {})
    cfg["name"] = name
    return cfg
