"""gymnasium wrappers for the two levels of the hierarchy and the flat ablation.

All three drive the same sim (`stgat_hrl_ros.sim.make_env`) through the same core.pipeline stages
as the in-process policies, so what is trained is exactly what `GatHrlStack` runs:

    ControllerEnv  one step = one frame (0.1 s). obs = s-bar^c, action = (steer, thr/brake, signal).
                   Plans come from the rule planner (optionally perturbed: slower targets, lateral
                   offsets, so the controller learns to track what a SAC planner may ask for).
                   reward = R_con (eq. 12), info["cost"] = the risk module's penalty (RiskStage).
    PlannerEnv     one step = `period` frames with the controller frozen (a PolicyNet, or the
                   Stanley tracker). obs = s-bar^p, action = (d_end, v_target). reward = R_path.
    FlatEnv        one step = one frame, obs = ego-on-route + nearest neighbours, action = command.

Every env reports info["expert_action"]: what the classical stage would do in the same state
(the demonstration / BC label), and info["outcome"], info["terms"] (reward terms).
`reset(seed=..., options={"scenario": ...})` picks the scenario (else round-robin).
"""
from __future__ import annotations

from typing import Dict, Optional, Sequence

import gymnasium as gym
import numpy as np

from ..core.control.tracker import ControllerStage
from ..core.control.wcsac_controller import (
    CONTROLLER_ACT_DIM,
    CONTROLLER_FIELDS,
    WCSACController,
    action_to_command,
    command_to_action,
    plan_frame,
)
from ..core.flat import FLAT_OBS_DIM, FlatObserver
from ..core.perception.stage import PerceptionStage
from ..core.pipeline import Pipeline
from ..core.planning.lanes import lane_speed_gain
from ..core.planning.sac_planner import PLANNER_ACT_DIM, PLANNER_FIELDS, SACPlanner, SACPlannerParams
from ..core.prediction.stage import PredictionStage
from ..core.risk import RiskStage
from ..core.types import EGO
from ..drivers.classical import ClassicalStack
from ..sim import make_env
from . import reward_terms as R


class _World:
    """One sim env per scenario + the perception / prediction / risk stages, held by a
    core.pipeline.Pipeline (`stages`) whose sense / context_of / contexts the envs chain them with;
    the planner and controller are the env's own (`stages.planner` / `stages.controller` where the
    env sets them), stepped by the env where it injects the learner's action."""

    def __init__(self, scenarios: Sequence[str], prediction: str = "cv", sensor: str = "front",
                 vehicles: Optional[int] = None, time_limit_s: Optional[float] = None, stgat_weights=None):
        self.scenarios = tuple(scenarios)
        self.envs = {sc: make_env(sc, vehicles=vehicles, time_limit_s=time_limit_s) for sc in self.scenarios}
        self.stages = Pipeline(PerceptionStage(sensor=sensor), PredictionStage(prediction, weights=stgat_weights),
                               None, RiskStage(), None)
        self.perception, self.prediction, self.risk = self.stages.perception, self.stages.prediction, self.stages.risk
        self.latent_dim = int(self.prediction.model.latent_dim) if prediction == "stgat" else 32
        self.env = None
        self.scenario = None
        self._episodes = 0

    def reset(self, seed: Optional[int], options: Optional[dict]):
        sc = (options or {}).get("scenario") or self.scenarios[self._episodes % len(self.scenarios)]
        self._episodes += 1
        self.scenario, self.env = sc, self.envs[sc]
        obs, info = self.env.reset(seed=seed)
        self.perception.reset(seed)          # as Pipeline.reset: the episode's seed for the sensing draws
        self.prediction.reset()
        self.risk.reset()
        return obs, info["route"]

    def sense(self, obs):
        return self.stages.sense(obs)

    def close(self):
        for e in self.envs.values():
            e.close()


class ControllerEnv(gym.Env):
    """Controller level (see module docstring)."""

    metadata = {"render_modes": []}

    def __init__(self, scenarios: Sequence[str] = ("roundabout",), context: str = "none", prediction: str = "cv",
                 sensor: str = "front", vehicles: Optional[int] = None, time_limit_s: Optional[float] = None,
                 perturb_plans: float = 0.0, stgat_weights=None,
                 seed: int = 0, state_fields: Sequence[str] = CONTROLLER_FIELDS,
                 control_reward_overrides: Optional[Dict[str, float]] = None):
        self.world = _World(scenarios, prediction, sensor, vehicles, time_limit_s, stgat_weights)
        self.context = context
        self.control_w = R.control_weights(control_reward_overrides)
        self.perturb_plans = float(perturb_plans)
        self.controller = WCSACController(None, context=context, latent_dim=self.world.latent_dim,
                                          fields=state_fields)
        self.expert = ControllerStage("stanley")
        self.obs_dim = self.controller.obs_dim
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (self.obs_dim,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (CONTROLLER_ACT_DIM,), np.float32)
        self._rng = np.random.default_rng(seed)
        self.planner = None

    def _pipeline(self, obs):
        w = self.world
        graph, pred = w.sense(obs)
        ctx = w.stages.context_of(self.context, graph, pred)
        act = None
        if self.planner.needs_replan():
            act = self.planner.rule_action(obs.ego)
            if self._perturbed:
                if self._pert is None or self._rng.random() < 0.25:
                    self._pert = (self._rng.uniform(0.3, 1.0), self._rng.uniform(-0.3, 0.3))
                _, v = self.planner.action_to_targets(act)
                act = self.planner.targets_to_action(self._pert[1] * self.planner.route.lane_width,
                                                     v * self._pert[0])
        plan = self.planner.step(obs.t, obs.ego, np.zeros(0, np.float32), action=act)
        risk = w.risk.step(plan, pred, obs.ego)
        state = self.controller.state(obs.t, obs.ego, plan, ctx, risk)
        expert = command_to_action(self.expert.step(obs.t, obs.ego, plan, ctx, risk))
        self._plan, self._risk = plan, risk
        return state, expert

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        obs, route = self.world.reset(seed, options)
        self.route = route
        # planner used only to *generate* rule plans through the same code path as SAC plans
        self.planner = SACPlanner(None, context="none", scenario=self.world.scenario)
        self.planner.reset(route)
        self.controller.reset(route)
        self.expert.reset(route)
        pert = (options or {}).get("perturb")
        self._perturbed = (self._rng.random() < self.perturb_plans) if pert is None else bool(pert)
        self._pert = None
        self._obs = obs
        state, expert = self._pipeline(obs)
        self._state = state
        self._prev = dict(steer=float(obs.ego[EGO["steer"]]), D=self.controller.last_errors[1])
        return state, {"expert_action": expert, "scenario": self.world.scenario, "route": route}

    def step(self, action):
        cmd = action_to_command(action)
        plan = self._plan
        obs, _, terminated, truncated, info = self.world.env.step(cmd)
        outcome = info["outcome"]
        state, expert = self._pipeline(obs)
        _, D, phi, _, phi_pre = self.controller.last_errors
        v = float(obs.ego[EGO["speed"]])
        v_ref = float(np.interp(obs.t - plan.t0 + 0.5, plan.times, plan.v))
        steer = float(cmd[0])
        reward, terms = R.controller_reward(
            outcome=outcome, v=v, v_ref=v_ref, heading_error=phi, heading_error_pre=phi_pre, steer=steer,
            steer_prev=self._prev["steer"], lateral_velocity=R.body_lateral_velocity(obs.ego), D=D,
            D_prev=self._prev["D"], plan_end=self._plan is not plan, control_w=self.control_w)
        self._prev = dict(steer=steer, D=D)
        cost = 1.0 if outcome == "collision" else min(float(self._risk.risk), 1.0)
        self._obs = obs
        return state, reward, terminated, truncated, {
            "outcome": outcome, "cost": cost, "expert_action": expert, "terms": terms,
            "scenario": self.world.scenario, "abs_D": abs(D)}

    def close(self):
        self.world.close()


class PlannerEnv(gym.Env):
    """Planner level: one step = `period` frames, controller frozen (module docstring)."""

    metadata = {"render_modes": []}

    def __init__(self, scenarios: Sequence[str] = ("roundabout",), context: str = "none", prediction: str = "cv",
                 sensor: str = "front", vehicles: Optional[int] = None, time_limit_s: Optional[float] = None,
                 controller_policy=None, controller_context: str = "none",
                 period: int = 5, stgat_weights=None, seed: int = 0, terminal: Optional[Dict[str, float]] = None,
                 lat_acc_max: float = 4.0, path_reward_overrides: Optional[Dict[str, float]] = None,
                 state_fields: Sequence[str] = PLANNER_FIELDS, time_cost: float = 0.0,
                 yield_range: float = SACPlannerParams.yield_range):
        self.world = _World(scenarios, prediction, sensor, vehicles, time_limit_s, stgat_weights)
        self.context, self.controller_context, self.period = context, controller_context, period
        self.terminal_w = terminal or {"success": 10.0, "collision": 20.0, "timeout": 5.0}
        self.lat_acc_max = float(lat_acc_max)
        self.time_cost = float(time_cost)     # [1/s] reward_terms.planner_reward's r_time
        self.path_w = R.path_weights(path_reward_overrides)
        self.controller_policy = controller_policy
        self.world.stages.planner_context, self.world.stages.controller_context = context, controller_context
        ld = self.world.latent_dim
        self.planner = SACPlanner(None, context=context, scenario=self.world.scenarios[0], period=period, latent_dim=ld,
                                  fields=state_fields, params=SACPlannerParams(yield_range=float(yield_range)))
        self._field = {f: i for i, f in enumerate(self.planner.fields)}
        self.obs_dim = self.planner.obs_dim
        if controller_policy is not None:
            fields = tuple(getattr(controller_policy, "meta", {}).get("state_fields") or CONTROLLER_FIELDS)
            self.controller = WCSACController(controller_policy, context=controller_context, latent_dim=ld,
                                              fields=fields)
        else:
            self.controller = ControllerStage("stanley")
        self.world.stages.planner, self.world.stages.controller = self.planner, self.controller
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (self.obs_dim,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (PLANNER_ACT_DIM,), np.float32)

    def _contexts(self, graph, pred):
        return self.world.stages.contexts(graph, pred)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        obs, route = self.world.reset(seed, options)
        self.route = route
        self.planner.scenario = self.world.scenario
        self.planner.reset(route)
        self.controller.reset(route)
        self._obs = obs
        self._graph, self._pred = self.world.sense(obs)
        self._c_p, self._c_c = self._contexts(self._graph, self._pred)
        state = self.planner.state(obs.ego, self._c_p)
        self._t_since_change, self._t_prev_change = 1e9, 1e9
        self._state = state
        return state, {"expert_action": self.planner.rule_action(obs.ego), "scenario": self.world.scenario,
                       "route": route}

    def step(self, action):
        w, obs = self.world, self._obs
        plan0 = self.planner.step(obs.t, obs.ego, self._c_p, action=np.asarray(action, np.float64))
        W = self.route.lane_width
        d_start = float(self.planner.last_obs[self._field["d"]]) * W
        s_start = float(self.planner.last_obs[self._field["progress"]]) * max(self.planner.frame.length, 1.0)
        d_end, _ = self.planner.action_to_targets(action)
        # r_lane2's speed gain: what the target lane allows against the current one (core.planning.lanes)
        gain = lane_speed_gain(self.planner.frame, self._graph, s_start, W * round(d_start / W), W * round(d_end / W),
                               W, self.planner.v_max)
        risk0 = w.risk.step(plan0, self._pred, obs.ego)
        fr = plan_frame(plan0)
        sum_D, sum_cost, n = 0.0, 0.0, 0
        terminated = truncated = False
        outcome = None
        for f in range(self.period):
            plan = plan0 if f == 0 else self.planner.step(obs.t, obs.ego, self._c_p)
            risk = risk0 if f == 0 else w.risk.step(plan, self._pred, obs.ego)
            cmd = self.controller.step(obs.t, obs.ego, plan, self._c_c, risk)
            obs, _, terminated, truncated, info = w.env.step(cmd)
            outcome = info["outcome"]
            self._graph, self._pred = w.sense(obs)
            self._c_p, self._c_c = self._contexts(self._graph, self._pred)
            _, dD = fr.to_frenet(obs.ego[[EGO["x"], EGO["y"]]])
            sum_D += abs(float(dD))
            sum_cost += 1.0 if outcome == "collision" else min(float(risk.risk), 1.0)
            n += 1
            if terminated or truncated:
                break
        self._obs = obs
        state = self.planner.state(obs.ego, self._c_p)
        d_now, phi_now = float(state[self._field["d"]]) * W, float(state[self._field["phi"]])
        lane_changed = abs(d_end - d_start) > 0.5 * self.route.lane_width
        self._t_since_change = 0.0 if lane_changed else self._t_since_change + n * 0.1
        reward, terms = R.planner_reward(
            self.terminal_w, outcome=outcome, lane_changed=lane_changed,
            kept_lane=abs(d_now) < 0.5 * self.route.lane_width, speed=float(obs.ego[EGO["speed"]]),
            heading_error=phi_now, speed_gain=gain,
            plan_collides=risk0.conflict, plan_infeasible=R.plan_lateral_accel(plan0) > self.lat_acc_max,
            route_deviation=abs(float(plan0.d[-1])) if plan0.d is not None else 0.0,
            time_since_lane_change=self._t_since_change if not lane_changed else self._t_prev_change,
            tracking_error=sum_D / max(n, 1), path_w=self.path_w, elapsed_s=n * w.env.dt,
            time_cost=self.time_cost)
        if lane_changed:
            self._t_prev_change = 0.0
        self._state = state
        return state, reward, terminated, truncated, {
            "outcome": outcome, "cost": sum_cost, "expert_action": self.planner.rule_action(obs.ego),
            "terms": terms, "scenario": w.scenario, "frames": n}

    def close(self):
        self.world.close()


class FlatEnv(gym.Env):
    """flat-sac ablation: observation -> command every frame; R_con w.r.t. the route centre line with
    the rule planner's curve-limited speed as v_ref. Expert = the classical stack's command."""

    metadata = {"render_modes": []}

    def __init__(self, scenarios: Sequence[str] = ("roundabout",), sensor: str = "front",
                 vehicles: Optional[int] = None, time_limit_s: Optional[float] = None,
                 seed: int = 0, control_reward_overrides: Optional[Dict[str, float]] = None, **_):
        self.scenarios = tuple(scenarios)
        self.control_w = R.control_weights(control_reward_overrides)
        self.envs = {sc: make_env(sc, vehicles=vehicles, time_limit_s=time_limit_s) for sc in self.scenarios}
        self.sensor = sensor
        self.perception = PerceptionStage(sensor=sensor)
        self.observer = FlatObserver(self.scenarios[0])
        self.obs_dim = FLAT_OBS_DIM
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (self.obs_dim,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (CONTROLLER_ACT_DIM,), np.float32)
        self._episodes = 0
        self.world = self  # the loop reads env.world.scenario

    def _observe(self, obs):
        state, v_curve = self.observer(obs.ego, self.perception.step(obs))
        expert = command_to_action(self.expert.act(obs))
        return state, expert, v_curve

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        sc = (options or {}).get("scenario") or self.scenarios[self._episodes % len(self.scenarios)]
        self._episodes += 1
        self.scenario, self.env = sc, self.envs[sc]
        obs, info = self.env.reset(seed=seed)
        self.route = info["route"]
        self.observer.reset(self.route, sc)
        self.expert = ClassicalStack(scenario=sc, sensor=self.sensor)
        self.expert.reset(self.route, seed or 0)
        self.perception.reset()
        state, expert, self._v_curve = self._observe(obs)
        self._prev = dict(steer=float(obs.ego[EGO["steer"]]), D=float(state[1] * 2.0))
        self._k = 0
        return state, {"expert_action": expert, "scenario": sc, "route": self.route}

    def step(self, action):
        cmd = action_to_command(action)
        v_ref = self._v_curve
        obs, _, terminated, truncated, info = self.env.step(cmd)
        outcome = info["outcome"]
        state, expert, self._v_curve = self._observe(obs)
        v, D, phi, phi_pre = float(obs.ego[EGO["speed"]]), float(state[1] * 2.0), float(state[2]), float(state[4])
        self._k += 1
        reward, terms = R.controller_reward(
            outcome=outcome, v=v, v_ref=v_ref, heading_error=phi, heading_error_pre=phi_pre, steer=float(cmd[0]),
            steer_prev=self._prev["steer"], lateral_velocity=R.body_lateral_velocity(obs.ego), D=D,
            D_prev=self._prev["D"], plan_end=self._k % 5 == 0, control_w=self.control_w)
        self._prev = dict(steer=float(cmd[0]), D=D)
        return state, reward, terminated, truncated, {
            "outcome": outcome, "cost": 1.0 if outcome == "collision" else 0.0, "expert_action": expert,
            "terms": terms, "scenario": self.scenario, "abs_D": abs(D)}

    def close(self):
        for e in self.envs.values():
            e.close()
