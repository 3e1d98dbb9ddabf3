"""The learned drivers: `gat-hrl` / `hrl-mlp` / `gat-hrl-noaeb` (GatHrlStack: perception ->
prediction -> SAC planner -> risk -> WCSAC controller) and the `flat-sac` ablation, with the
lookup of their packaged weight files (config.WEIGHTS_DIR).

Weights default to weights/hrl_{planner,controller}_<context>_{<scenario>|both}.pt, and the ST-GAT
file must be the one the planner was trained with (matching_stgat_weights checks its sha256).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence, Tuple

import numpy as np

from ..config import MAPLESS_WEIGHTS_DIR, SENSOR_WEIGHTS_DIRS, STGAT_CONTEXT_WEIGHTS, WEIGHTS_DIR
from ..core.anomaly import AnomalyParams
from ..core.control.shield import aeb_override
from ..core.control.wcsac_controller import CONTROLLER_FIELDS, WCSACController, WCSACControllerParams, action_to_command
from ..core.flat import FLAT_OBS_DIM, FlatObserver
from ..core.perception.sensor import FRONT_FOV_DEG, TRACK_MEMORY_S
from ..core.perception.stage import PerceptionStage
from ..core.perception.stress import SensingStress
from ..core.pipeline import Pipeline
from ..core.planning.blocked import BlockedLanePass
from ..core.planning.sac_planner import MAPLESS_PLANNER_FIELDS, PLANNER_FIELDS, SACPlanner, SACPlannerParams
from ..core.prediction.context import CONTEXTS
from ..core.prediction.stage import PredictionStage
from ..core.risk import RiskStage, aeb_conflict_time
from ..core.types import EGO, Observation, Route
from ..core.weights import HRLWeightsError, PolicyNet, policy_file_stem
from .classical import ClassicalStack


def _weights_in(folder: Path, stage: str, context: str, scenario: str) -> Path:
    own = folder / f"{policy_file_stem(stage, context, scenario)}.pt"
    return own if own.is_file() else folder / f"{policy_file_stem(stage, context, 'both')}.pt"


def default_weights(stage: str, context: str, scenario: str, sensor: str = "front") -> Path:
    """The sensor rig's own file (config.SENSOR_WEIGHTS_DIRS: weights/ for the front camera,
    weights/surround/ for the 360 deg rig), hrl_<stage>_<context>_<scenario>.pt if present, else
    ..._both.pt; where the rig has none, the front camera's file."""
    if sensor not in SENSOR_WEIGHTS_DIRS:
        raise ValueError(f"sensor must be one of {', '.join(SENSOR_WEIGHTS_DIRS)}, got {sensor!r}")
    own = _weights_in(SENSOR_WEIGHTS_DIRS[sensor], stage, context, scenario)
    return own if own.is_file() else _weights_in(WEIGHTS_DIR, stage, context, scenario)


def trained_against(planner: Path, context: str, scenario: str, sensor: str = "front") -> Path:
    """The controller file a planner was trained against: the one beside it (a folder of weights
    trained together, e.g. weights/surround/), else default_weights'."""
    beside = _weights_in(Path(planner).parent, "controller", context, scenario)
    return beside if beside.is_file() else default_weights("controller", context, scenario, sensor)


# ------------------------------------------------------------------------------------ loading
@dataclass
class HrlConfig:
    """The files one learned stack runs on, resolved once for the in-process stack and the graph."""
    planner_weights: Path
    controller_weights: Path
    controller_context: str
    stgat_weights: Optional[Path]   # None: no ST-GAT in this stack


def matching_stgat_weights(want: Optional[str], given=None) -> Optional[Path]:
    """The ST-GAT weights whose c_t a policy was trained on (sha256 `want`): `given` if passed, else
    weights/hrl_stgat_context.pt (shipped with the planner) when its sha256 matches, else the
    committed default; raises when the chosen file's sha256 differs from the policy's record."""
    from ..core.files import sha256_file
    from ..core.prediction.stgat import DEFAULT_WEIGHTS

    if want is None:
        return Path(given) if given else None
    if given is None:
        own = STGAT_CONTEXT_WEIGHTS
        given = own if own.is_file() and sha256_file(own) == want else None
    have = sha256_file(given or DEFAULT_WEIGHTS) if Path(given or DEFAULT_WEIGHTS).is_file() else None
    if have != want:
        raise HRLWeightsError(
            f"the policy was trained on the c_t of ST-GAT weights {want[:12]}..., but the available "
            f"ST-GAT weights are {str(have)[:12]}...: retrain it (stgat-hrl train ... --context stgat "
            f"--prediction stgat) or pass the matching stgat_weights")
    return Path(given or DEFAULT_WEIGHTS)


def resolve_hrl(scenario: str, context: str = "stgat", prediction: Optional[str] = None, planner_weights=None,
                controller_weights=None, stgat_weights=None, controller_context: Optional[str] = None,
                sensor: str = "front") -> HrlConfig:
    """Which planner / controller / ST-GAT files a `context` stack uses in `scenario`: the planner
    defaults to weights/hrl_planner_<context>_<scenario|both>.pt; the controller is the one the
    planner was trained against (its manifest's controller_context); the ST-GAT file is the one
    whose sha256 the planner (or, failing that, the controller) records. One resolution for
    GatHrlStack and the launcher, so the graph runs the same files as the in-process stack."""
    if context not in CONTEXTS:
        raise ValueError(f"context must be one of {CONTEXTS}, got {context!r}")
    prediction = prediction or ("stgat" if context == "stgat" else "cv")
    pw = Path(planner_weights or default_weights("planner", context, scenario, sensor))
    pmeta = PolicyNet(pw, check_manifest=False).meta
    cctx = controller_context or pmeta.get("controller_context") or context
    cw = Path(controller_weights or trained_against(pw, cctx, scenario, sensor))
    sw = None
    if prediction == "stgat" or "stgat" in (context, cctx):
        want = pmeta.get("stgat_sha256") or PolicyNet(cw, check_manifest=False).meta.get("stgat_sha256")
        sw = matching_stgat_weights(want, stgat_weights)
    return HrlConfig(pw, cw, cctx, sw)


def _latent_dim(net: PolicyNet, fields: Sequence[str], context: str) -> int:
    return net.obs_dim - len(fields) if context == "stgat" else 32


def stage_weights(stage) -> Optional[Tuple[Path, str]]:
    """(path, sha256) of the weights file a stage drives on: a SAC planner's or WCSAC controller's
    policy file, a prediction stage's ST-GAT file; None for the rule-based and kinematic stages."""
    net = getattr(stage, "policy", None)          # core.weights.PolicyNet
    if getattr(net, "path", None) is not None:
        return Path(net.path), net.sha256
    return getattr(getattr(stage, "model", None), "weights_file", None)


def load_sac_planner(scenario: str, context: str = "stgat", weights=None, period: int = 5) -> SACPlanner:
    """A SACPlanner on trained weights (default weights/hrl_planner_<context>_<scenario|both>.pt)."""
    net = PolicyNet(weights or default_weights("planner", context, scenario),
                    expect={"stage": "planner", "context": context})
    fields = tuple(net.meta.get("state_fields") or PLANNER_FIELDS)   # files without the key: map-aware
    # the yield-zone distance scale it was trained with (files without the key: the default 50 m)
    params = SACPlannerParams(yield_range=float(net.meta.get("yield_range", SACPlannerParams.yield_range)))
    planner = SACPlanner(net, context=context, scenario=scenario, period=period, fields=fields, params=params,
                         latent_dim=_latent_dim(net, fields, context))
    if net.obs_dim != planner.obs_dim:
        raise HRLWeightsError(f"planner weights expect obs {net.obs_dim}, this planner builds {planner.obs_dim}")
    return planner


def load_wcsac_controller(context: str = "none", weights=None, scenario: str = "both",
                          params: Optional[WCSACControllerParams] = None) -> WCSACController:
    """A WCSACController on trained weights (default weights/hrl_controller_<context>_<scenario|both>.pt)."""
    net = PolicyNet(weights or default_weights("controller", context, scenario),
                    expect={"stage": "controller", "context": context})
    fields = tuple(net.meta.get("state_fields") or CONTROLLER_FIELDS)
    ctrl = WCSACController(net, context=context, params=params or WCSACControllerParams(), fields=fields,
                           latent_dim=_latent_dim(net, fields, context))
    if net.obs_dim != ctrl.obs_dim:
        raise HRLWeightsError(f"controller weights expect obs {net.obs_dim}, this controller builds {ctrl.obs_dim}")
    return ctrl


# ------------------------------------------------------------------------------------ in-process
class GatHrlStack(ClassicalStack):
    """`gat-hrl` (context "stgat") and `hrl-mlp` (context "mlp") in-process policies: Perception ->
    Prediction -> SACPlanner -> Risk -> WCSACController, chained exactly like ClassicalStack.

    prediction: "stgat" for gat-hrl (the risk module and c_t both come from ST-GAT); hrl-mlp
    uses "cv" for the risk module (no ST-GAT anywhere). risk_prediction: the risk module's
    predictor when it should differ from `prediction` (e.g. "cv": c_t from ST-GAT, boxes from CV). Weights default to
    weights/hrl_{planner,controller}_<context>_{<scenario>|both}.pt. aeb_time [s]: the AEB shield (0 = off);
    stall_s [s]: the standoff release behind it (core.control.shield.StallBreaker; 0 = off, needs the AEB).
    mapless: `gat-hrl-mapless`, the paper's claim: the planner file (default weights/mapless/) must have
    been trained on eq. 5's state (MAPLESS_PLANNER_FIELDS) and the StallBreaker reads no yield zones,
    so nothing from the map but the route's Frenet frame reaches the stack.
    anomaly: the risk-constrained response (core.anomaly; None = off): the risk module also checks the
    constant-velocity boxes of vehicles that do not move as predicted.
    aeb_hold_s [s]: the AEB hold (WCSACControllerParams.aeb_hold_s; 0 = off, needs the AEB; in no policy);
    aeb_hold_queue: only after stops behind a vehicle standing in the ego's lane (aeb_hold_queue there).
    """

    def __init__(self, scenario: str = "roundabout", sensor: str = "front", context: str = "stgat",
                 prediction: Optional[str] = None, planner_period: int = 5, planner_weights=None,
                 controller_weights=None, stgat_weights=None, controller_context: Optional[str] = None,
                 risk_prediction: Optional[str] = None, aeb_time: float = 0.0,
                 memory_s: float = TRACK_MEMORY_S, stall_s: float = 0.0, fov_deg: float = FRONT_FOV_DEG,
                 sensing: Optional[SensingStress] = None, mapless: bool = False, pass_blocked: bool = False,
                 anomaly: Optional[AnomalyParams] = None, aeb_hold_s: float = 0.0, aeb_hold_queue: bool = False,
                 yield_gate_s: float = 0.0):
        prediction = prediction or ("stgat" if context == "stgat" else "cv")
        self.name = {"stgat": "gat-hrl", "mlp": "hrl-mlp"}.get(context, f"hrl-{context}")
        self.scenario = scenario
        if mapless:
            self.name = f"{self.name}-mapless"
            stem = policy_file_stem("planner", context, "both")
            planner_weights = planner_weights or MAPLESS_WEIGHTS_DIR / f"{stem}.pt"
        cfg = resolve_hrl(scenario, context, prediction=prediction, planner_weights=planner_weights,
                          controller_weights=controller_weights, stgat_weights=stgat_weights,
                          controller_context=controller_context, sensor=sensor)
        self.files = cfg   # the files this stack runs (ros.policy_params gives the node graph the same)
        planner = load_sac_planner(scenario, context, cfg.planner_weights, period=planner_period)
        if mapless and tuple(planner.fields) != MAPLESS_PLANNER_FIELDS:
            raise HRLWeightsError(f"{cfg.planner_weights}: a mapless stack needs a planner trained on eq. 5's "
                                  f"state (stgat-hrl train --stage planner --state mapless), this one reads "
                                  f"{', '.join(f for f in planner.fields if f not in MAPLESS_PLANNER_FIELDS)}")
        if pass_blocked and mapless:
            raise ValueError("the blocked-lane pass reads the map's adjacent lanes and conflict zones: not mapless")
        planner.passer = BlockedLanePass() if pass_blocked else None
        self.stgat_weights = cfg.stgat_weights
        # the risk module's predictor (default: the same one); "cv" with prediction "stgat" keeps c_t
        # from ST-GAT but checks the plan against constant-velocity boxes
        self.risk_prediction_kind = risk_prediction or prediction
        self.context, self.controller_context = context, cfg.controller_context
        Pipeline.__init__(
            self, PerceptionStage(sensor=sensor, memory_s=memory_s, fov_deg=fov_deg, sensing=sensing),
            PredictionStage(prediction, weights=cfg.stgat_weights),
            planner,
            RiskStage(motion_check=aeb_time > 0, anomaly=anomaly, crossing_check=yield_gate_s > 0),
            load_wcsac_controller(cfg.controller_context, cfg.controller_weights, scenario,
                                  WCSACControllerParams(aeb_time=aeb_time, stall_s=stall_s, aeb_hold_s=aeb_hold_s,
                                                        aeb_hold_queue=aeb_hold_queue, breaker_reads_map=not mapless,
                                                        yield_gate_s=yield_gate_s)),
            planner_context=context, controller_context=cfg.controller_context,
            risk_prediction=(None if self.risk_prediction_kind == prediction
                             else PredictionStage(self.risk_prediction_kind, weights=cfg.stgat_weights)))

    # reset() and act(): ClassicalStack's, the same five stages chained by core.pipeline.Pipeline


class FlatSacDriver:
    """`flat-sac` ablation: one SAC policy from observations (ego state on the route + nearest
    neighbours, through the same sensor rig) straight to the low-level command; no hierarchy."""

    name = "flat-sac"

    def __init__(self, scenario: str = "roundabout", sensor: str = "front", weights=None, aeb_time: float = 0.0,
                 aeb_margin: float = WCSACControllerParams.aeb_margin, memory_s: float = TRACK_MEMORY_S,
                 fov_deg: float = FRONT_FOV_DEG, sensing: Optional[SensingStress] = None):
        self.scenario = scenario
        self.aeb_time, self.aeb_margin = float(aeb_time), float(aeb_margin)
        self.perception = PerceptionStage(sensor=sensor, memory_s=memory_s, fov_deg=fov_deg, sensing=sensing)
        self.net = PolicyNet(weights or default_weights("flat", "mlp", scenario, sensor), expect={"stage": "flat"})
        if self.net.obs_dim != FLAT_OBS_DIM:
            raise HRLWeightsError(f"flat weights expect obs {self.net.obs_dim}, need {FLAT_OBS_DIM}")
        self.observer = FlatObserver(scenario)

    def reset(self, route: Route, seed: int = 0) -> None:
        self.route = route
        self.perception.reset(seed)
        self.observer.reset(route)

    def observe(self, obs: Observation) -> np.ndarray:
        graph = self._graph = self.perception.step(obs)
        return self.observer(obs.ego, graph)[0]

    def act(self, obs: Observation) -> np.ndarray:
        cmd = action_to_command(self.net(self.observe(obs)))
        if self.aeb_time > 0:
            aeb_override(cmd, float(obs.ego[EGO["speed"]]), aeb_conflict_time(obs.ego, self._graph),
                         self.aeb_time, self.aeb_margin)
        return cmd
