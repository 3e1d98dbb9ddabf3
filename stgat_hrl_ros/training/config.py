"""Training configuration: params/hrl_training.yaml `common` merged with one named config."""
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


def load_config(name: str = "default", path: Optional[str] = None, overrides: Optional[Dict] = None) -> Dict:
    """The merged configuration dict for `name` (smoke | default | any key under `configs`)."""
    data = yaml.safe_load(Path(path or params_file("hrl_training.yaml")).read_text())
    configs = data.get("configs", {})
    if name not in configs:
        raise ValueError(f"unknown training config {name!r}; available: {sorted(configs)}")
    cfg = _merge(data["common"], configs[name] or {})
    cfg = _merge(cfg, overrides or {})
    cfg["name"] = name
    return cfg
