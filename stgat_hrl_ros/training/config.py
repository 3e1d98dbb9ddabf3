"""Training configuration: params/hrl_training.yaml `common` merged with one named config."""
from __future__ import annotations

import copy
from pathlib import Path
from typing import Any, Dict, Optional

import yaml

PARAMS_FILE = Path(__file__).resolve().parents[2] / "params" / "hrl_training.yaml"


def _merge(base: Dict[str, Any], over: Dict[str, Any]) -> Dict[str, Any]:
    out = copy.deepcopy(base)
    for k, v in (over or {}).items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _find_params() -> Path:
    if PARAMS_FILE.is_file():
        return PARAMS_FILE
    try:  # installed (colcon / pip data_files): share/stgat_hrl_ros/params
        from ament_index_python.packages import get_package_share_directory  # type: ignore

        p = Path(get_package_share_directory("stgat_hrl_ros")) / "params" / "hrl_training.yaml"
        if p.is_file():
            return p
    except Exception:
        pass
    raise FileNotFoundError(f"training parameters not found: {PARAMS_FILE}")


def load_config(name: str = "default", path: Optional[str] = None, overrides: Optional[Dict] = None) -> Dict:
    """The merged configuration dict for `name` (smoke | default | any key under `configs`)."""
    data = yaml.safe_load(Path(path or _find_params()).read_text())
    configs = data.get("configs", {})
    if name not in configs:
        raise ValueError(f"unknown training config {name!r}; available: {sorted(configs)}")
    cfg = _merge(data["common"], configs[name] or {})
    cfg = _merge(cfg, overrides or {})
    cfg["name"] = name
    return cfg
