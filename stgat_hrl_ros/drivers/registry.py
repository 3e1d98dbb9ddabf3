"""Policy registry: a name on the command line -> a Driver (reset(route, seed), act(obs) -> cmd).

Every driver sees the world through the same sensor rig and acts through the same low-level
command, so their success rates are comparable.
"""
from __future__ import annotations

from typing import Callable, Dict, Optional, Tuple

from ..config import HIERARCHICAL, POLICIES
from ..core.anomaly import AnomalyParams
from ..core.perception.sensor import FRONT_FOV_DEG, TRACK_MEMORY_S, SensorRig
from ..core.perception.stress import SensingStress
from ..core.prediction.context import CONTEXTS
from ..core.prediction.stage import PredictionStage

# [s] AEB shield of the learned drivers (core.control.shield.aeb_override): brake when the ego's current
# motion meets a predicted / constant-velocity box sooner than this. `gat-hrl-noaeb` is the pure
# learned stack, so the table shows what the shield adds.
AEB_TIME_S = 1.0
# [s] standoff release of the hierarchical drivers behind that shield (core.control.shield.StallBreaker):
# after this long at rest with the plan asking to move, the AEB quiet and no yield line ahead, creep.
STALL_S = 4.0

# the AEB hold (core.control.wcsac_controller, aeb_hold_s / aeb_hold_queue; in no policy by default):
# "always" after every AEB act, "queue" only after stops behind a vehicle standing in the ego's lane
AEB_HOLDS = ("off", "always", "queue")
AEB_HOLD_S = 1.0   # [s] how long the AEB must have been quiet before the policy has the pedals again
# the risk-constrained response (risk_response) is two parts: the risk stage's anomaly guard
# (core.anomaly) and, in the learned stacks with the AEB, this hold (docs/FINDINGS.md § 26: it keeps
# the car from creeping into a queued car while noisy detections make the AEB flicker); an aeb_hold
# given beside risk_response replaces it (e.g. "off": the response without the hold)
RESPONSE_AEB_HOLD = "queue"
# [s] the yield gate of the map-aware learned stacks (core.control.shield.YieldGate): gap acceptance at
# a yield line, the ego held short of the zone while its crossing check meets a box sooner than this
# after the ego would have cleared the junction
YIELD_GATE_S = 1.0
YIELD_GATE_DEFAULT = False   # whether those stacks drive with it when the yield_gate option is not given
# the on / off options, and what each is when not given: the blocked-lane pass (core.planning.blocked;
# docs/FINDINGS.md section 22: on with the front camera too) and the yield gate
SWITCH_DEFAULTS: Dict[str, bool] = {"pass_blocked": True, "yield_gate": YIELD_GATE_DEFAULT}


# the options that only some policies take: option -> the policies it applies to
OPTION_POLICIES: Dict[str, Tuple[str, ...]] = {
    "planner_weights": HIERARCHICAL,
    "controller_weights": HIERARCHICAL,
    "risk_prediction": HIERARCHICAL,
    "context": ("gat-hrl", "gat-hrl-noaeb"),
    "stgat_weights": ("gat-hrl", "gat-hrl-noaeb", "gat-hrl-mapless"),
    "flat_weights": ("flat-sac",),
    "pass_blocked": ("classical", "gat-hrl", "hrl-mlp"),
    "risk_response": HIERARCHICAL,
    "aeb_hold": ("gat-hrl", "gat-hrl-mapless", "hrl-mlp"),     # the learned stacks with the AEB shield
    "yield_gate": ("gat-hrl", "hrl-mlp"),                       # those that may read the map's yield zones
}
RISK_PREDICTIONS = PredictionStage.KINDS     # the risk module's predictor option


def switch_on(option: str, policy: str, given: Optional[bool] = None) -> Optional[bool]:
    """Whether `policy` drives with the on / off `option` (SWITCH_DEFAULTS): None for the policies
    without it (OPTION_POLICIES), else `given`, by default SWITCH_DEFAULTS[option]."""
    if policy not in OPTION_POLICIES[option]:
        return None
    return SWITCH_DEFAULTS[option] if given is None else bool(given)


def switches(policy: str, options: Optional[Dict] = None) -> Dict[str, bool]:
    """{option: on} of every on / off option `policy` has, given in `options` or by default: what a
    record of its run says (evaluation.runner.spec_from_record reads an absent one as off)."""
    on = {k: switch_on(k, policy, (options or {}).get(k)) for k in SWITCH_DEFAULTS}
    return {k: v for k, v in on.items() if v is not None}


def check_options(name: str, **options) -> Dict[str, object]:
    """The policy options given (not None), checked: each must apply to policy `name`
    (OPTION_POLICIES) and context / risk_prediction must be known values; ValueError naming the
    option otherwise. risk_response on brings its AEB hold (RESPONSE_AEB_HOLD) where the policy has
    one and no aeb_hold is given, so the options returned are those the policy runs with."""
    given = {k: v for k, v in options.items() if v is not None}
    for key in given:
        if key not in OPTION_POLICIES:
            raise ValueError(f"unknown policy option {key!r}; known: {', '.join(OPTION_POLICIES)}")
        if name not in OPTION_POLICIES[key]:
            raise ValueError(f"{key} applies to {', '.join(OPTION_POLICIES[key])}, not {name!r}")
    if given.get("context") is not None and given["context"] not in CONTEXTS:
        raise ValueError(f"context must be one of {', '.join(CONTEXTS)}, got {given['context']!r}")
    if given.get("risk_prediction") is not None and given["risk_prediction"] not in RISK_PREDICTIONS:
        raise ValueError(f"risk_prediction must be one of {', '.join(RISK_PREDICTIONS)}, "
                         f"got {given['risk_prediction']!r}")
    if given.get("aeb_hold") is not None and given["aeb_hold"] not in AEB_HOLDS:
        raise ValueError(f"aeb_hold must be one of {', '.join(AEB_HOLDS)}, got {given['aeb_hold']!r}")
    if given.get("risk_response") and "aeb_hold" not in given and name in OPTION_POLICIES["aeb_hold"]:
        given["aeb_hold"] = RESPONSE_AEB_HOLD       # the response's own hold (recorded as given)
    return given


def make_driver(name: str, scenario: str = "roundabout", sensor: str = "front", memory_s: float = TRACK_MEMORY_S,
                planner_weights: Optional[str] = None, controller_weights: Optional[str] = None,
                fov_deg: float = FRONT_FOV_DEG, sensing: Optional[SensingStress] = None,
                context: Optional[str] = None, risk_prediction: Optional[str] = None,
                stgat_weights: Optional[str] = None, flat_weights: Optional[str] = None,
                pass_blocked: Optional[bool] = None, risk_response: Optional[bool] = None,
                aeb_hold: Optional[str] = None, yield_gate: Optional[bool] = None):
    """Build the driver called `name` for `scenario` with a 'front' (fov_deg [deg] wide) or
    'surround' sensor rig and memory_s [s] of track coasting (core.perception.sensor.TrackMemory; 0 = the
    paper's memoryless camera).
    sensing: stresses on every policy's detections (core.perception.stress; None = none), seeded
    by the driver's reset(route, seed).
    Options for some policies only (OPTION_POLICIES; refused, naming the option, for the others):
    planner_weights / controller_weights: other .pt files (with their .json manifests) for the
    hierarchical policies, e.g. a retrained pair, instead of the packaged ones;
    risk_prediction: the hierarchical stacks' risk-module predictor (cv | ctrv | stgat) when it
    should differ from the stack's own (gat-hrl: stgat, hrl-mlp: cv);
    context: the planner's c_t of gat-hrl / gat-hrl-noaeb instead of stgat (stgat | mlp | none);
    stgat_weights: the ST-GAT file of gat-hrl / gat-hrl-noaeb (it must be the one the planner
    was trained on: drivers.learned.matching_stgat_weights);
    flat_weights: another flat-sac policy file;
    pass_blocked: the planner's pass of a vehicle that blocks the route lane (core.planning.blocked)
    for classical, gat-hrl and hrl-mlp, default: switch_on (gat-hrl-noaeb is the learned
    stack alone and gat-hrl-mapless reads no map, so neither has it);
    risk_response: the hierarchical stacks' risk-constrained response: vehicles that do not move as
    predicted are checked at constant velocity too (core.anomaly), and the learned stacks with the
    AEB hold its brake behind a queued car (RESPONSE_AEB_HOLD); default off;
    aeb_hold: the AEB hold of the learned stacks with the AEB (AEB_HOLDS; default off, or the
    response's);
    yield_gate: gap acceptance at yield lines for gat-hrl and hrl-mlp (core.control.shield.YieldGate,
    YIELD_GATE_S; default: switch_on)."""
    if name not in POLICIES:
        raise ValueError(f"unknown policy {name!r}; known: {', '.join(POLICIES)}")
    opts = check_options(name, planner_weights=planner_weights, controller_weights=controller_weights,
                         risk_prediction=risk_prediction, context=context, stgat_weights=stgat_weights,
                         flat_weights=flat_weights, pass_blocked=pass_blocked, risk_response=risk_response,
                         aeb_hold=aeb_hold, yield_gate=yield_gate)
    rig = SensorRig(sensor, fov_deg=float(fov_deg))   # checks fov_deg for every policy
    m, f = float(memory_s), rig.fov_deg
    w = {k: opts.get(k) for k in ("planner_weights", "controller_weights", "risk_prediction", "stgat_weights")}
    w["anomaly"] = AnomalyParams() if opts.get("risk_response") else None
    if opts.get("aeb_hold", "off") != "off":       # only the policies with the AEB get here (OPTION_POLICIES)
        w.update(aeb_hold_s=AEB_HOLD_S, aeb_hold_queue=opts["aeb_hold"] == "queue")
    if switch_on("yield_gate", name, opts.get("yield_gate")):
        w["yield_gate_s"] = YIELD_GATE_S
    ctx = opts.get("context", "stgat")
    pb = bool(switch_on("pass_blocked", name, opts.get("pass_blocked")))
    builders: Dict[str, Callable] = {
        "idm": lambda: _baselines().IDMDriver(sensor=rig, memory_s=m, sensing=sensing),
        "fsm-ttc": lambda: _baselines().FSMTTCDriver(sensor=rig, memory_s=m, sensing=sensing),
        "classical": lambda: _classical().ClassicalStack(scenario=scenario, sensor=sensor, memory_s=m, fov_deg=f,
                                                         sensing=sensing, pass_blocked=pb),
        # the learned stacks: SAC planner + WCSAC controller, and the two ablations
        "gat-hrl": lambda: _learned().GatHrlStack(scenario=scenario, sensor=sensor, context=ctx, aeb_time=AEB_TIME_S,
                                              memory_s=m, stall_s=STALL_S, fov_deg=f, sensing=sensing,
                                              pass_blocked=pb, **w),
        "gat-hrl-noaeb": lambda: _learned().GatHrlStack(scenario=scenario, sensor=sensor, context=ctx, memory_s=m,
                                                    fov_deg=f, sensing=sensing, **w),
        # the paper's mapless claim: planner state eq. 5 + c_t (a planner file trained with --state mapless,
        # checked), controller eq. 6 + c_t, a StallBreaker that reads no yield zones
        "gat-hrl-mapless": lambda: _learned().GatHrlStack(
            scenario=scenario, sensor=sensor, context="stgat", aeb_time=AEB_TIME_S, memory_s=m, stall_s=STALL_S,
            fov_deg=f, sensing=sensing, mapless=True, **w),
        "hrl-mlp": lambda: _learned().GatHrlStack(scenario=scenario, sensor=sensor, context="mlp", aeb_time=AEB_TIME_S,
                                              memory_s=m, stall_s=STALL_S, fov_deg=f, sensing=sensing,
                                              pass_blocked=pb, **w),
        "flat-sac": lambda: _learned().FlatSacDriver(scenario=scenario, sensor=sensor, aeb_time=AEB_TIME_S, memory_s=m,
                                                fov_deg=f, sensing=sensing, weights=opts.get("flat_weights")),
    }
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
