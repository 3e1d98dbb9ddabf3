"""Policy registry: a name on the command line -> a Driver (reset(route, seed), act(obs) -> cmd).

Every driver sees the world through the same sensor rig and acts through the same low-level
command, so their success rates are comparable.
"""
from __future__ import annotations

from typing import Callable, Dict, Optional

from ..config import HIERARCHICAL, POLICIES
from ..core.perception.sensor import FRONT_FOV_DEG, TRACK_MEMORY_S, SensorRig
from ..core.perception.stress import SensingStress

# [s] AEB shield of the learned drivers (core.control.shield.aeb_override): brake when the ego's current
# motion meets a predicted / constant-velocity box sooner than this. `gat-hrl-noaeb` is the pure
# learned stack, so the table shows what the shield adds.
AEB_TIME_S = 1.0
# [s] standoff release of the hierarchical drivers behind that shield (core.control.shield.StallBreaker):
# after this long at rest with the plan asking to move, the AEB quiet and no yield line ahead, creep.
STALL_S = 4.0


def make_driver(name: str, scenario: str = "roundabout", sensor: str = "front", memory_s: float = TRACK_MEMORY_S,
                planner_weights: Optional[str] = None, controller_weights: Optional[str] = None,
                fov_deg: float = FRONT_FOV_DEG, sensing: Optional[SensingStress] = None):
    """Build the driver called `name` for `scenario` with a 'front' (fov_deg [deg] wide) or
    'surround' sensor rig and memory_s [s] of track coasting (core.sensor.TrackMemory; 0 = the
    paper's memoryless camera).
    planner_weights / controller_weights: other .pt files (with their .json manifests) for the
    hierarchical policies, e.g. a retrained pair, instead of the packaged ones.
    sensing: stresses on every policy's detections (core.perception.stress; None = none), seeded
    by the driver's reset(route, seed)."""
    rig = SensorRig(sensor, fov_deg=float(fov_deg))   # checks fov_deg for every policy
    m, f = float(memory_s), rig.fov_deg
    if (planner_weights or controller_weights) and name not in HIERARCHICAL:
        raise ValueError(f"planner/controller weights apply to {', '.join(HIERARCHICAL)}, not {name!r}")
    w = {"planner_weights": planner_weights, "controller_weights": controller_weights}
    builders: Dict[str, Callable] = {
        "idm": lambda: _baselines().IDMDriver(sensor=rig, memory_s=m, sensing=sensing),
        "fsm-ttc": lambda: _baselines().FSMTTCDriver(sensor=rig, memory_s=m, sensing=sensing),
        "classical": lambda: _classical().ClassicalStack(scenario=scenario, sensor=sensor, memory_s=m, fov_deg=f,
                                                         sensing=sensing),
        # the learned stacks (issue 5): SAC planner + WCSAC controller, and the two ablations
        "gat-hrl": lambda: _learned().GatHrlStack(scenario=scenario, sensor=sensor, context="stgat", aeb_time=AEB_TIME_S,
                                              memory_s=m, stall_s=STALL_S, fov_deg=f, sensing=sensing, **w),
        "gat-hrl-noaeb": lambda: _learned().GatHrlStack(scenario=scenario, sensor=sensor, context="stgat", memory_s=m,
                                                    fov_deg=f, sensing=sensing, **w),
        "hrl-mlp": lambda: _learned().GatHrlStack(scenario=scenario, sensor=sensor, context="mlp", aeb_time=AEB_TIME_S,
                                              memory_s=m, stall_s=STALL_S, fov_deg=f, sensing=sensing, **w),
        "flat-sac": lambda: _learned().FlatSacDriver(scenario=scenario, sensor=sensor, aeb_time=AEB_TIME_S, memory_s=m,
                                                fov_deg=f, sensing=sensing),
    }
    if name not in POLICIES:
        raise ValueError(f"unknown policy {name!r}; known: {', '.join(POLICIES)}")
    return builders[name]()


def _baselines():
    from . import baselines
    return baselines


def _learned():
    from . import learned
    return learned


def _classical():
    from . import classical
    return classical
