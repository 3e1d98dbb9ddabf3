"""Node parameters: typed, with descriptors (description, range or choices, read-only), core
parameter dataclasses exposed field by field, and ParameterError for a refused value (the node
exits 2 naming the parameter)."""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, Optional, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.node import Node

from ..config import SCENARIOS, WEIGHTS_DIR


class ParameterError(Exception):
    """A parameter value refused at start. The node exits non-zero with this message."""

    def __init__(self, name: str, reason: str):
        self.name, self.reason = name, reason
        super().__init__(f"invalid parameter '{name}': {reason}")


_PTYPE = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


READ_ONLY_WHY = "read-only: fixed at start (the node's stage, topics or episode plan are built from it; restart the node to change it)"


def declare(node: Node, name: str, default: Any, description: str, *, lo: Optional[float] = None,
            hi: Optional[float] = None, choices: Optional[Sequence[str]] = None, step: float = 0.0,
            read_only: bool = True, on_set: Optional[Callable[[Any], None]] = None) -> Any:
    """Declare one typed parameter with a descriptor (and range / choices) and return its value.
    Out-of-range, wrong-type or unknown-choice values raise ParameterError naming the parameter.
    on_set: the parameter is settable at run time (`ros2 param set`): a new value is checked like
    a start value (type, range, choices; refused naming the parameter) and then handed to on_set.
    Without it the parameter is read-only and the descriptor says why (READ_ONLY_WHY)."""
    read_only = read_only and on_set is None
    if read_only:
        description = f"{description} [{READ_ONLY_WHY}]"
    else:
        description = f"{description} [settable at run time]"
    desc = ParameterDescriptor(name=name, description=description, read_only=read_only)
    kind = type(default)
    if isinstance(default, (list, tuple)):
        desc.type = ParameterType.PARAMETER_STRING_ARRAY
        default = list(default)
    else:
        desc.type = _PTYPE[kind]
    if choices:
        desc.additional_constraints = f"one of: {', '.join(choices)}"
    if kind is float and (lo is not None or hi is not None):
        desc.floating_point_range = [FloatingPointRange(from_value=float(-1e300 if lo is None else lo),
                                                        to_value=float(1e300 if hi is None else hi), step=float(step))]
    if kind is int and (lo is not None or hi is not None):
        desc.integer_range = [IntegerRange(from_value=int(-(2 ** 62) if lo is None else lo),
                                           to_value=int(2 ** 62 if hi is None else hi), step=int(step))]
    try:
        value = node.declare_parameter(name, default, desc).value
    except InvalidParameterValueException as e:
        rng = f" (allowed range [{lo}, {hi}])" if (lo is not None or hi is not None) else ""
        raise ParameterError(name, f"{_why(e)}{rng}") from None
    except (InvalidParameterTypeException, ParameterUninitializedException) as e:
        raise ParameterError(name, f"wrong type, expected {kind.__name__}: {_why(e)}") from None
    if kind is float and isinstance(value, int):  # tolerate 5 for 5.0 in YAML is NOT done by rclpy; keep exact type
        value = float(value)
    if choices and value not in choices:
        raise ParameterError(name, f"{value!r} is not one of {list(choices)}")
    if on_set is not None:
        _runtime(node)[name] = (kind, lo, hi, tuple(choices or ()), on_set)
    return value


def _runtime(node: Node) -> Dict[str, tuple]:
    """The node's run-time settable parameters, with one on-set callback that validates them."""
    reg = getattr(node, "_stgat_runtime_params", None)
    if reg is None:
        reg = node._stgat_runtime_params = {}
        node.add_on_set_parameters_callback(lambda params: _on_set(reg, params))
    return reg


def _on_set(reg: Dict[str, tuple], params) -> "object":
    """Accept all of `params` or none: every settable one is checked first, then applied."""
    from rcl_interfaces.msg import SetParametersResult

    checked = []
    for prm in params:
        if prm.name not in reg:
            continue            # rclpy refuses read-only ones itself (the descriptor), with its own reason
        kind, lo, hi, choices, apply = reg[prm.name]
        v = prm.value
        if kind is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if type(v) is not kind:
            return SetParametersResult(successful=False,
                                       reason=f"invalid parameter '{prm.name}': expected {kind.__name__}, got {v!r}")
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            return SetParametersResult(successful=False,
                                       reason=f"invalid parameter '{prm.name}': {v!r} outside [{lo}, {hi}]")
        if choices and v not in choices:
            return SetParametersResult(successful=False,
                                       reason=f"invalid parameter '{prm.name}': {v!r} is not one of {list(choices)}")
        checked.append((apply, v))
    for apply, v in checked:
        apply(v)
    return SetParametersResult(successful=True)


def _why(e: Exception) -> str:
    s = str(e).strip()
    return s.splitlines()[-1] if s else type(e).__name__


def declare_dataclass(node: Node, prefix: str, cls, description: str, positive: Iterable[str] = ()) -> Any:
    """Expose every float/int field of a core parameter dataclass as `<prefix>.<field>` (defaults
    from core, so node and in-process defaults cannot differ) and build the dataclass.
    A ValueError from the dataclass's own validation is reported against the parameter it names."""
    pos = set(positive)
    kw = {}
    for f in dataclasses.fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore
        if isinstance(default, bool) or not isinstance(default, (int, float)):
            continue
        lo = 0.0 if f.name in pos else None
        kw[f.name] = declare(node, f"{prefix}.{f.name}", default, f"{description}: {f.name} (see {cls.__module__}."
                             f"{cls.__name__})", lo=(type(default)(lo) if lo is not None else None))
    try:
        return cls(**kw)
    except (ValueError, TypeError) as e:
        name = next((n for n in kw if n in str(e)), next(iter(kw), prefix))
        raise ParameterError(f"{prefix}.{name}", str(e)) from None


def build_stage(param: str, factory: Callable[[], Any]) -> Any:
    """Construct a core stage; a ValueError (e.g. an unknown kind) is refused against `param`."""
    try:
        return factory()
    except ValueError as e:
        raise ParameterError(param, str(e)) from None
    except FileNotFoundError as e:
        raise ParameterError(param, f"model weights not found: {e}") from None
    except RuntimeError as e:  # core's WeightsError / HRLWeightsError: missing, corrupt or mismatched file
        raise ParameterError(param, f"{type(e).__name__}: {e}") from None


def weights_file(value: str) -> Optional[str]:
    """A weights parameter's file: '' = None (the stage's packaged default), a bare file name not
    found here = that file in the package's weights/ directory (so a parameter file can name a
    packaged file wherever the package is installed), else the path as given."""
    if not value:
        return None
    p = Path(value)
    if len(p.parts) == 1 and not p.exists():
        return str(WEIGHTS_DIR / p)
    return value


def declare_learned(node: Node, prefix: str, default_context: str) -> Dict[str, Optional[str]]:
    """The parameters of a trained stage (planner `sac.*`, controller `wcsac.*`) and the scenario:
    {"scenario", "weights" (weights_file: None = packaged for scenario + context), "context"}."""
    return {
        "scenario": declare(node, "scenario", SCENARIOS[0], "scenario (state one-hot, packaged weights)",
                            choices=SCENARIOS),
        "weights": weights_file(declare(node, f"{prefix}.weights", "", f"{prefix} weights file ('' = packaged "
                                        f"for scenario and {prefix}.context; a bare name = that file of the "
                                        f"package's weights/)")),
        "context": declare(node, f"{prefix}.context", default_context, "c_t of eq. 7 the weights were trained on",
                           choices=("stgat", "none")),
    }
