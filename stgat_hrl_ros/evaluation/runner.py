"""The episode runner behind `stgat-hrl evaluate` and the node graph's bridge: seeded episodes
(drive_episode, which the bridge drives with the graph as its driver), optional worker processes,
and the result record (evaluation.records) both write."""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, Iterable, List, Optional

import numpy as np

from ..core.perception.sensor import TRACK_MEMORY_S
from ..scaleout import local_pool, one_thread
from .records import summarise


@dataclass(frozen=True)
class EpisodeSpec:
    scenario: str
    policy: str
    seed: int
    vehicles: Optional[int] = None
    sensor: str = "front"
    memory_s: float = TRACK_MEMORY_S
    time_limit_s: Optional[float] = None     # [s] None = the scenario's
    planner_weights: Optional[str] = None    # other SAC planner / WCSAC controller files (drivers.registry.make_driver)
    controller_weights: Optional[str] = None
    fov_deg: Optional[float] = None          # [deg] front camera FOV, None = core.perception.sensor.FRONT_FOV_DEG
    intent: str = "signal"                   # the objects' turn_signal: sim.make_env intent (signal | oracle | none)
    stress: tuple = ()                       # ((name, level), ...): evaluation.stress (traffic + sensing)
    options: tuple = ()                      # ((name, value), ...): make_driver's other policy options


def build_driver(spec: EpisodeSpec):
    """The driver `spec` names (drivers.registry.make_driver), not yet reset."""
    from ..drivers.registry import make_driver

    from .stress import split_stress

    fov = {} if spec.fov_deg is None else {"fov_deg": spec.fov_deg}
    return make_driver(spec.policy, scenario=spec.scenario, sensor=spec.sensor, memory_s=spec.memory_s,
                       planner_weights=spec.planner_weights, controller_weights=spec.controller_weights,
                       sensing=split_stress(dict(spec.stress))[1], **fov, **dict(spec.options))


def drive_episode(env, driver, seed: int, on_obs: Optional[Callable] = None, command_sha256: bool = False) -> Dict:
    """Reset `env` and `driver` with `seed` and drive to the outcome.
    on_obs(obs, info): called with every observation: the reset's (before driver.reset), then each
    step's. command_sha256: also return the sha256 of the float64 commands applied, in order
    (equal digests = bit-identical episodes).
    Returns {seed, outcome, sim_time_s, steps[, command_sha256]} (one entry of episodes_detail)."""
    obs, info = env.reset(seed=seed)
    if on_obs is not None:
        on_obs(obs, info)
    driver.reset(info["route"], seed)
    digest = hashlib.sha256() if command_sha256 else None
    steps = 0
    while True:
        cmd = driver.act(obs)
        if digest is not None:
            digest.update(np.ascontiguousarray(cmd, dtype=np.float64).tobytes())
        obs, _, terminated, truncated, info = env.step(cmd)
        steps += 1
        if on_obs is not None:
            on_obs(obs, info)
        if terminated or truncated:
            break
    out = episode_detail(seed, info["outcome"], info["sim_time_s"], steps)
    if digest is not None:
        out["command_sha256"] = digest.hexdigest()
    if info.get("stress"):
        out["stress"] = info["stress"]      # what the traffic stresses did (sim/stress.py report)
    return out


def episode_detail(seed: int, outcome: str, sim_time_s: float, steps: int) -> Dict:
    """One episode of a record's episodes_detail (the graph's `fault` episodes too)."""
    return {"seed": int(seed), "outcome": outcome, "sim_time_s": round(float(sim_time_s), 3), "steps": int(steps)}


def build_env(spec: EpisodeSpec):
    """The simulator `spec` names (sim.make_env with its traffic stresses), not yet reset."""
    from ..sim import make_env

    from .stress import split_stress

    return make_env(spec.scenario, vehicles=spec.vehicles, time_limit_s=spec.time_limit_s, intent=spec.intent,
                    stress=split_stress(dict(spec.stress))[0])


def spec_from_record(rec: Dict, seed: int) -> EpisodeSpec:
    """The EpisodeSpec with which `evaluate` ran episode `seed` of its record `rec`: the same
    policy options, weight files, stresses, sensor and limits (a replay drives the same episode)."""
    from ..drivers.registry import OPTION_POLICIES, SWITCH_DEFAULTS

    from .stress import check_stress

    opts = {k: (v["path"] if isinstance(v, dict) else v) for k, v in rec.items() if k in OPTION_POLICIES}
    for option in SWITCH_DEFAULTS:                  # a record written before the option drove without it
        if rec["policy"] in OPTION_POLICIES[option]:
            opts.setdefault(option, False)
    return EpisodeSpec(rec["scenario"], rec["policy"], int(seed), rec.get("vehicles"), rec.get("sensor", "front"),
                       rec.get("memory_s", TRACK_MEMORY_S), rec.get("time_limit_s"),
                       opts.pop("planner_weights", None), opts.pop("controller_weights", None), rec.get("fov_deg"),
                       rec.get("intent", "signal"), tuple(check_stress(rec.get("stress") or {}).items()),
                       tuple(sorted(opts.items())))


def run_episode(spec: EpisodeSpec) -> Dict:
    """Drive one seeded episode (fresh env and driver) to its outcome; see drive_episode."""
    one_thread()
    env = build_env(spec)
    result = drive_episode(env, build_driver(spec), spec.seed)
    env.close()
    return result


def run_conditions(scenario: str, sensor: str = "front", time_limit_s: Optional[float] = None,
                   fov_deg: Optional[float] = None, intent: str = "signal") -> Dict:
    """What an evaluation record (in-process or the node graph's) says about how its episodes ran:
    the time limit in force (sim.DEFAULT_TIME_LIMIT_S when none is given), the front camera's
    FOV [deg] only when one is given (checked against the sensor: ValueError) and the intent the
    objects carry (sim.make_env) only when it is not the default "signal" (records without it
    from before sim/signals.py existed carry the route's turn, i.e. "oracle")."""
    from ..sim import DEFAULT_TIME_LIMIT_S
    from ..sim.signals import DEFAULT_INTENT, INTENTS

    out = {"time_limit_s": DEFAULT_TIME_LIMIT_S[scenario] if time_limit_s is None else float(time_limit_s)}
    if fov_deg is not None:
        from ..core.perception.sensor import check_front_fov

        out["fov_deg"] = check_front_fov(sensor, fov_deg)
    if intent not in INTENTS:
        raise ValueError(f"intent must be one of {INTENTS}, got {intent!r}")
    if intent != DEFAULT_INTENT:
        out["intent"] = intent
    return out


def recorded_rig(sensor: str, fov_deg: Optional[float]) -> Optional[float]:
    """The front-camera FOV a record names for a rig: None (not recorded) for the surround rig and
    for the default 90 deg camera unless it was given, else the FOV."""
    return None if sensor != "front" or fov_deg is None else float(fov_deg)


def driver_files(policy: str, scenario: str, sensor: str = "front", memory_s: float = TRACK_MEMORY_S,
                 options: Optional[Dict] = None) -> Dict[str, Dict[str, str]]:
    """The weight files a learned policy drives on, {part: {path, sha256}} (paths relative to the
    package's weights/ where they lie there); {} for the rule-based ones. Builds the driver once,
    so a policy option that does not apply, or a missing file, fails before any episode."""
    from ..core.files import sha256_file
    from ..drivers.registry import make_driver

    drv = make_driver(policy, scenario=scenario, sensor=sensor, memory_s=memory_s, **(options or {}))
    files = getattr(drv, "files", None)
    parts = ({"planner": files.planner_weights, "controller": files.controller_weights, "stgat": files.stgat_weights}
             if files is not None else {"flat": getattr(getattr(drv, "net", None), "path", None)})
    return {k: {"path": weights_name(v), "sha256": sha256_file(v)} for k, v in parts.items() if v is not None}


def weights_name(path) -> str:
    """A weights file as records name it: relative to the package's weights/ where it lies there
    (`hrl_planner_stgat_both.pt`, `surround/...`), else its absolute path."""
    from ..config import WEIGHTS_DIR

    p, root = Path(path).resolve(), WEIGHTS_DIR.resolve()
    return str(p.relative_to(root)) if p.is_relative_to(root) else str(p)


class EvaluationInputError(ValueError):
    """What an evaluation was given is wrong (an option, a stress, a weights file, a count): raised
    by `evaluate` before its first episode, with the reason."""


def evaluate(scenario: str, policy: str, episodes: int, seed_start: int, workers: int = 1,
             vehicles: Optional[int] = None, sensor: str = "front", progress: bool = True,
             memory_s: float = TRACK_MEMORY_S, time_limit_s: Optional[float] = None,
             planner_weights: Optional[str] = None, controller_weights: Optional[str] = None,
             fov_deg: Optional[float] = None, backend: str = "local", ray_address: Optional[str] = None,
             intent: str = "signal", stress: Optional[Dict[str, float]] = None,
             context: Optional[str] = None, risk_prediction: Optional[str] = None,
             stgat_weights: Optional[str] = None, flat_weights: Optional[str] = None,
             pass_blocked: Optional[bool] = None, risk_response: Optional[bool] = None,
             aeb_hold: Optional[str] = None, yield_gate: Optional[bool] = None) -> Dict:
    """Run `episodes` seeds starting at `seed_start`; `workers` > 1 uses separate processes.
    backend "ray": the episodes run as Ray tasks (scaleout.ray_map; a local cluster of `workers`
    cores, or the cluster at ray_address), the record identical to the local backend's.
    time_limit_s: [s] episode limit, None = the scenario's (sim.DEFAULT_TIME_LIMIT_S); always recorded.
    fov_deg: [deg] the front camera's field of view, None = 90 (recorded only when given).
    intent: what the other vehicles' turn_signal carries (sim.make_env: "signal" = their indicators,
    "oracle" = their route's turn, "none" = 0; recorded when not "signal").
    planner_weights / controller_weights / stgat_weights / flat_weights, context, risk_prediction,
    pass_blocked, risk_response, aeb_hold, yield_gate:
    the policy options of drivers.registry.make_driver (refused for the policies they do not
    apply to); when given they are checked by building one driver before any episode runs and
    recorded (a file with its sha256).
    stress: {name: level} (evaluation.stress: traffic and sensing stresses), recorded as `stress`
    when given, with the stalled-car results counted (`stalled_counts`) when it has `stalled`."""
    from tqdm import tqdm

    from ..drivers.registry import check_options, switches
    from .stress import check_stress, stress_record

    try:    # what the run is given, checked before its first episode
        if backend not in ("local", "ray"):
            raise ValueError(f"backend must be 'local' or 'ray', got {backend!r}")
        if vehicles is not None and int(vehicles) < 0:
            raise ValueError(f"vehicles must be >= 0, got {vehicles}")
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        extra = run_conditions(scenario, sensor, time_limit_s, fov_deg, intent)   # FOV / intent checked before any episode
        given = check_options(policy, planner_weights=planner_weights, controller_weights=controller_weights,
                              context=context, risk_prediction=risk_prediction, stgat_weights=stgat_weights,
                              flat_weights=flat_weights, pass_blocked=pass_blocked, risk_response=risk_response,
                              aeb_hold=aeb_hold, yield_gate=yield_gate)
        if given:
            from ..core.files import sha256_file

            for key, val in given.items():
                extra[key] = {"path": str(val), "sha256": sha256_file(val)} if key.endswith("_weights") else val
        extra.update(switches(policy, given))     # recorded for every policy that has them, default or not
        files = driver_files(policy, scenario, sensor, memory_s, given)    # builds one driver: options checked
        if files:
            extra["weights"] = files
        options = tuple((k, v) for k, v in given.items() if k not in ("planner_weights", "controller_weights"))
        specs = [EpisodeSpec(scenario, policy, seed_start + i, vehicles, sensor, memory_s, time_limit_s,
                             planner_weights, controller_weights, extra.get("fov_deg"), intent,
                             tuple(check_stress(stress or {}).items()), options) for i in range(episodes)]
    except (ValueError, OSError, RuntimeError) as e:   # RuntimeError: core.weights.WeightsError
        raise EvaluationInputError(str(e)) from e
    bar = tqdm(total=len(specs), desc=f"{policy}@{scenario}", disable=not progress, unit="ep")
    details: List[Dict] = []

    def _tick(results: Iterable[Dict]):
        for r in results:
            details.append(r)
            bar.update(1)
            bar.set_postfix(success=f"{sum(d['outcome'] == 'success' for d in details) / len(details):.3f}")

    if backend == "ray":
        from ..scaleout import ray_map

        _tick(ray_map(run_episode, specs, workers=max(1, workers), address=ray_address))
    elif workers <= 1:
        _tick(run_episode(s) for s in specs)
    else:
        with local_pool(workers) as pool:
            _tick(pool.map(run_episode, specs, chunksize=max(1, len(specs) // (workers * 8))))
    bar.close()
    if stress is not None:
        extra.update(stress_record(stress, details))
    return summarise(scenario, policy, seed_start, details, sensor=sensor, vehicles=vehicles, memory_s=memory_s,
                     **extra)
