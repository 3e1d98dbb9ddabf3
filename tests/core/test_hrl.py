"""The learned stages (core/planning/sac_planner.py, core/control/wcsac_controller.py, drivers/learned.py): action/command mapping, states, replanning, weights files, and
the in-process stack driving the real sim."""
import json

import numpy as np
import pytest

from stgat_hrl_ros.core.control.wcsac_controller import (
    CONTROLLER_FIELDS,
    WCSACController,
    action_to_command,
    command_to_action,
)
from stgat_hrl_ros.core.perception.features import GraphHistory
from stgat_hrl_ros.core.planning.sac_planner import PLANNER_FIELDS, SACPlanner
from stgat_hrl_ros.core.prediction.context import MLP_K, MLP_OBJ_FEATS, context_dim, neighbour_features
from stgat_hrl_ros.core.risk import RiskAssessment
from stgat_hrl_ros.core.types import CMD, EGO, EGO_FIELDS, OBJ_FIELDS, POS_SCALE, Route
from stgat_hrl_ros.core.weights import HRLWeightsError, PolicyNet, save_policy
from stgat_hrl_ros.drivers.learned import WEIGHTS_DIR, FlatSacDriver, GatHrlStack


def _route(length=200.0):
    x = np.arange(0.0, length + 0.5, 0.5)
    return Route(centerline=np.stack([x, np.zeros_like(x)], 1), lane_width=4.0, speed_limit=10.0, route_id=3,
                 turn=1, entry="a", exit="b")


def _ego(x=10.0, y=0.0, yaw=0.0, v=5.0):
    e = np.zeros(len(EGO_FIELDS))
    e[EGO["x"]], e[EGO["y"]], e[EGO["yaw"]], e[EGO["speed"]] = x, y, yaw, v
    e[EGO["vx"]], e[EGO["vy"]] = v * np.cos(yaw), v * np.sin(yaw)
    e[EGO["length"]], e[EGO["width"]] = 5.0, 2.0
    return e


def test_action_command_mapping():
    cmd = action_to_command([0.3, 0.6, 0.8])
    assert cmd[CMD["steer"]] == pytest.approx(0.3)
    assert cmd[CMD["throttle"]] == pytest.approx(0.6) and cmd[CMD["brake"]] == 0.0
    assert cmd[CMD["turn_signal"]] == 1.0
    cmd = action_to_command([-2.0, -0.5, -0.2])
    assert cmd[CMD["steer"]] == -1.0 and cmd[CMD["throttle"]] == 0.0 and cmd[CMD["brake"]] == pytest.approx(0.5)
    assert cmd[CMD["turn_signal"]] == 0.0
    a = command_to_action(np.array([0.1, 0.0, 0.7, -1.0]))
    np.testing.assert_allclose(a, [0.1, -0.7, -1.0])
    np.testing.assert_allclose(action_to_command(a), [0.1, 0.0, 0.7, -1.0])


def test_neighbour_features_nearest_in_ego_frame():
    h = GraphHistory(T_h=3)
    ego = _ego(x=0.0, y=0.0, yaw=np.pi / 2)
    objs = np.zeros((3, len(OBJ_FIELDS)))
    objs[:, 0] = [4, 7, 9]
    objs[:, 1:3] = [[0.0, 10.0], [0.0, 40.0], [-5.0, 0.0]]      # ahead 10 m, ahead 40 m, 5 m west = left
    objs[:, 3] = np.pi / 2
    objs[:, 9:11] = [5.0, 2.0]
    h.push(0.0, ego, objs)
    f = neighbour_features(h.graph()).reshape(MLP_K, MLP_OBJ_FEATS)
    # nearest first: the car 5 m to the west is 5 m to the ego's left (ego faces north)
    assert f[0, 0] == pytest.approx(0.0, abs=1e-6) and f[0, 1] == pytest.approx(5.0 / POS_SCALE)
    assert f[1, 0] == pytest.approx(10.0 / POS_SCALE) and f[1, 1] == pytest.approx(0.0, abs=1e-6)
    assert f[2, 0] == pytest.approx(40.0 / POS_SCALE)
    assert f[:3, 2] == pytest.approx(1.0) and np.all(f[:3, 7] == 1.0) and np.all(f[3:] == 0.0)


def test_sac_planner_targets_and_period():
    calls = []

    def policy(obs):
        calls.append(obs)
        return np.array([0.25, 0.0])        # d_end = +1 m, v_target = 5 m/s

    p = SACPlanner(policy, context="none", scenario="fiveway", period=5)
    p.reset(_route())
    ego = _ego(v=5.0)
    plans = [p.step(0.1 * k, ego, np.zeros(0)) for k in range(11)]
    assert len(calls) == 3                      # frames 0, 5, 10
    assert plans[1] is plans[0] and plans[4] is plans[0] and plans[5] is not plans[0]
    obs = calls[0]
    assert obs.shape == (len(PLANNER_FIELDS),)
    assert obs[PLANNER_FIELDS.index("v")] == pytest.approx(0.5)
    assert obs[PLANNER_FIELDS.index("signal_left")] == 1.0
    assert obs[PLANNER_FIELDS.index("scenario_fiveway")] == 1.0
    assert plans[0].d[-1] == pytest.approx(1.0, abs=1e-6)
    assert plans[0].v[-1] == pytest.approx(5.0, abs=1e-6)
    assert p.action_to_targets([-1.0, 1.0]) == (-4.0, 10.0)
    np.testing.assert_allclose(p.targets_to_action(*p.action_to_targets([0.3, -0.4])), [0.3, -0.4])
    assert p.state(ego, np.zeros(32)).shape == obs.shape     # context 'none' ignores a latent
    pm = SACPlanner(policy, context="mlp", scenario="fiveway")
    pm.reset(_route())
    with pytest.raises(ValueError):
        pm.state(ego, np.zeros(3))               # context 'mlp' needs its 48 features


def test_wcsac_controller_state_signs():
    p = SACPlanner(lambda o: np.array([0.0, 1.0]), context="none", scenario="roundabout")
    p.reset(_route())
    ego = _ego(x=10.0, y=0.5, v=4.0)          # 0.5 m left of the plan
    plan = p.step(0.0, _ego(x=10.0, y=0.0, v=4.0), np.zeros(0))
    c = WCSACController(lambda o: np.array([0.0, 0.5, 0.0]), context="mlp")
    lat = np.zeros(MLP_K * MLP_OBJ_FEATS)
    risk = RiskAssessment(risk=0.4, first_conflict_time=1.5, first_conflict_index=0, min_distance=6.0)
    cmd = c.step(0.0, ego, plan, lat, risk)
    s = c.last_obs
    F = CONTROLLER_FIELDS
    assert s.shape == (len(F) + lat.size,)
    assert s[F.index("D")] == pytest.approx(0.25, abs=1e-3)
    assert s[F.index("v")] == pytest.approx(0.4)
    assert s[F.index("risk")] == pytest.approx(0.4) and s[F.index("ttc")] == pytest.approx(0.5)
    assert s[F.index("min_dist")] == pytest.approx(0.2)
    assert s[F.index("v_err")] > 0               # the plan accelerates towards 10 m/s
    assert cmd[CMD["throttle"]] == pytest.approx(0.5)


def test_policy_weights_roundtrip_and_checks(tmp_path):
    from stgat_hrl_ros.core.rl.sac import Actor

    actor = Actor(7, 2, (16, 16))
    path = tmp_path / "w.pt"
    sha = save_policy(path, actor.state_dict(), 7, 2, (16, 16), {"stage": "planner", "context": "none"})
    (tmp_path / "w.json").write_text(json.dumps({"sha256": sha}))
    net = PolicyNet(path, expect={"stage": "planner"})
    x = np.linspace(-1, 1, 7)
    import torch
    with torch.no_grad():
        want = torch.tanh(actor(torch.tensor(x, dtype=torch.float32)[None])[0])[0].numpy()
    np.testing.assert_allclose(net(x), want, atol=1e-6)
    assert np.all(np.abs(net(x * 100)) <= 1.0)
    with pytest.raises(HRLWeightsError, match="stage"):
        PolicyNet(path, expect={"stage": "controller"})
    (tmp_path / "w.json").write_text(json.dumps({"sha256": "0" * 64}))
    with pytest.raises(HRLWeightsError, match="sha256"):
        PolicyNet(path)
    with pytest.raises(HRLWeightsError, match="not found"):
        PolicyNet(tmp_path / "missing.pt")
    with pytest.raises(ValueError):
        net(np.zeros(3))


def _const_weights(tmp_path, stage, context, obs_dim, act_dim, bias):
    import torch

    from stgat_hrl_ros.core.rl.sac import Actor

    actor = Actor(obs_dim, act_dim, (8,))
    with torch.no_grad():
        for p in actor.parameters():
            p.zero_()
        actor.head.bias[:act_dim] = torch.tensor(bias)
    path = tmp_path / f"{stage}.pt"
    save_policy(path, actor.state_dict(), obs_dim, act_dim, (8,),
                    {"stage": stage, "context": context, "controller_context": "none"})
    return path


def test_hrl_stack_drives_the_sim(tmp_path):
    """A stack with constant policies (planner: lane centre at 6 m/s; controller: straight, light
    throttle) runs the real sim through the same stage chain as ClassicalStack."""
    from stgat_hrl_ros.sim import make_env

    pw = _const_weights(tmp_path, "planner", "mlp", len(PLANNER_FIELDS) + MLP_K * MLP_OBJ_FEATS, 2,
                        [0.0, 0.2])
    cw = _const_weights(tmp_path, "controller", "none", len(CONTROLLER_FIELDS), 3, [0.0, 0.2, 0.0])
    stack = GatHrlStack(scenario="fiveway", context="mlp", planner_weights=pw, controller_weights=cw)
    assert stack.name == "hrl-mlp" and stack.prediction.kind == "cv"
    env = make_env("fiveway", vehicles=4)
    obs, info = env.reset(seed=3)
    stack.reset(info["route"], 3)
    for k in range(12):
        cmd = stack.act(obs)
        assert cmd.shape == (4,)
        assert cmd[CMD["steer"]] == pytest.approx(0.0, abs=1e-6)
        assert cmd[CMD["throttle"]] == pytest.approx(np.tanh(0.2), abs=1e-5)
        obs, _, term, trunc, info = env.step(cmd)
        if term or trunc:
            break
    assert stack.planner.last_action is not None
    np.testing.assert_allclose(stack.planner.last_action, np.tanh([0.0, 0.2]), atol=1e-6)
    with pytest.raises(HRLWeightsError):
        GatHrlStack(scenario="fiveway", context="mlp", planner_weights=cw, controller_weights=cw)


def _shipped(*names):
    return all((WEIGHTS_DIR / n).is_file() for n in names)


@pytest.mark.skipif(not _shipped("hrl_planner_stgat_both.pt", "hrl_planner_mlp_both.pt", "hrl_flat_mlp_both.pt",
                                 "hrl_controller_mlp_both.pt", "hrl_controller_stgat_both.pt"), reason="trained weights not present")
@pytest.mark.parametrize("policy", ["gat-hrl", "hrl-mlp", "flat-sac"])
def test_committed_weights_drive(policy):
    """The shipped weights load through their manifests (sha256) and produce valid commands."""
    from stgat_hrl_ros.sim import make_env

    if policy == "flat-sac":
        drv = FlatSacDriver(scenario="roundabout")
    else:
        drv = GatHrlStack(scenario="roundabout", context="stgat" if policy == "gat-hrl" else "mlp")
        assert drv.name == policy
        # eq. 6 state + the ST-GAT latent (gat-hrl) / the nearest-neighbour features (hrl-mlp): eq. 7
        want = len(CONTROLLER_FIELDS) + context_dim("stgat" if policy == "gat-hrl" else "mlp")
        assert drv.controller.context == ("stgat" if policy == "gat-hrl" else "mlp")
        assert drv.controller.obs_dim == want
    env = make_env("roundabout", vehicles=6)
    obs, info = env.reset(seed=100000)
    drv.reset(info["route"], 100000)
    for _ in range(20):
        cmd = drv.act(obs)
        assert cmd.shape == (4,) and np.all(np.isfinite(cmd))
        assert -1 <= cmd[CMD["steer"]] <= 1 and 0 <= cmd[CMD["throttle"]] <= 1 and 0 <= cmd[CMD["brake"]] <= 1
        obs, _, term, trunc, info = env.step(cmd)
        if term or trunc:
            break
    assert obs.ego[EGO["speed"]] > 1.0       # it drives off


@pytest.mark.skipif(not _shipped("hrl_planner_stgat_both.pt"), reason="trained weights not present")
def test_gat_hrl_refuses_foreign_stgat_weights(tmp_path):
    """c_t of other ST-GAT weights means nothing to the planner: refused with a clear error."""
    from stgat_hrl_ros.core.prediction.stgat import STGAT, save_weights

    foreign = tmp_path / "other.pt"
    sha = save_weights(STGAT(), foreign)
    (tmp_path / "other.json").write_text(json.dumps({"sha256": sha}))
    with pytest.raises(HRLWeightsError, match="trained on the c_t of ST-GAT weights"):
        GatHrlStack(scenario="fiveway", context="stgat", stgat_weights=foreign)


# ------------------------------------------------------------------ standoff release on the shipped stack
# torch's float results differ between CPUs and a learned episode in traffic is chaotic, so no
# outcome, step count or release count of one is recorded here (nor a seed picked for what it did
# on one CPU). The standoff is made instead: the shipped gat-hrl stack (ST-GAT, SAC planner, risk
# with the AEB's motion check, WCSAC steering) on a five-way route with the right of way
# everywhere, behind a controller that keeps braking (the learned throttle replaced by full brake)
# -- what the learned controller does when it brakes for a conflict its plan predicts. Without
# the breaker the ego stands on its entry lane, so the traffic around it does not depend on the CPU
# either. The breaker's conditions are checked frame by frame on the inputs it was given, and the
# same run without it must stay in the standoff.
def _right_of_way_seed(scenario="fiveway"):
    """The first seed >= 100000 whose ego route has no zone where the ego must yield (simulator
    resets only, no learned model involved)."""
    from stgat_hrl_ros.sim import make_env

    env = make_env(scenario, vehicles=0)
    for seed in range(100000, 100200):
        _, info = env.reset(seed=seed)
        zones = info["route"].conflict_zones
        if zones and all(z.ego_has_priority for z in zones):
            return seed
    pytest.fail("no five-way route with the right of way everywhere in 200 seeds")


def _standoff_run(stall_s, seed, vehicles=0, time_limit_s=20.0):
    """The shipped stack behind a braking controller, every StallBreaker.apply call recorded:
    dicts of t, v (ego speed), plan_v, mct (motion conflict time), aeb, acted, before/after (command)."""
    from stgat_hrl_ros.drivers.registry import AEB_TIME_S
    from stgat_hrl_ros.sim import make_env

    drv = GatHrlStack(scenario="fiveway", sensor="surround", aeb_time=AEB_TIME_S, stall_s=stall_s)
    learned = drv.controller.policy

    def braking(obs):
        a = np.array(learned(obs), dtype=np.float64)
        a[1] = -1.0                                  # the learned steering, full brake
        return a

    drv.controller.policy = braking
    breaker, rows = drv.controller.breaker, []
    apply = breaker.apply

    def recorded(cmd, t, ego, plan_v_max, mct, aeb):
        before = cmd.copy()
        acted = apply(cmd, t, ego, plan_v_max, mct, aeb)
        rows.append(dict(t=t, v=float(ego[EGO["speed"]]), plan_v=plan_v_max, mct=mct, aeb=aeb, acted=acted,
                         before=before, after=cmd.copy()))
        return acted

    breaker.apply = recorded
    env = make_env("fiveway", vehicles=vehicles, time_limit_s=time_limit_s)
    obs, info = env.reset(seed=seed)
    drv.reset(info["route"], seed)
    while True:
        obs, _, term, trunc, info = env.step(drv.act(obs))
        if term or trunc:
            return rows, breaker, info


def _standoff_conditions(r, breaker):
    """StallBreaker's release test on one recorded call (these routes have no yield zone)."""
    return (not r["aeb"] and not np.isfinite(r["mct"]) and r["plan_v"] >= breaker.PLAN_GO_V
            and r["v"] < breaker.p.v_creep)


def _longest_unreleased_standoff(rows, breaker):
    """Most consecutive frames at rest with the conditions holding and the breaker not acting."""
    run = best = 0
    for r in rows:
        run = run + 1 if r["v"] < breaker.STALL_V and _standoff_conditions(r, breaker) and not r["acted"] else 0
        best = max(best, run)
    return best


@pytest.mark.skipif(not _shipped("hrl_planner_stgat_both.pt", "hrl_controller_stgat_both.pt"),
                    reason="trained weights not present")
@pytest.mark.parametrize("vehicles", [0, None], ids=["empty", "traffic"])
def test_stall_breaker_ends_a_standoff_of_the_shipped_stack(vehicles):
    """On an empty road and in traffic: without the breaker the standoff lasts to the time limit;
    with it the commands are the same until it acts, it acts only when its conditions hold (after
    stall_s at rest), changes only the pedals, the ego moves after each creep frame and gets further."""
    from stgat_hrl_ros.core.types import MAX_ACCEL
    from stgat_hrl_ros.drivers.registry import STALL_S

    seed = _right_of_way_seed()
    on, breaker, on_info = _standoff_run(STALL_S, seed, vehicles)
    off, off_breaker, off_info = _standoff_run(0.0, seed, vehicles)
    stall_frames = round(STALL_S / 0.1)

    # without the breaker: once stopped the ego never moves again although the breaker's conditions
    # hold (the plan asks to go, nothing is in the way) -- the standoff lasts to the time limit
    assert off_info["outcome"] == "timeout" and off_breaker.releases == 0 and not any(r["acted"] for r in off)
    k_stop = next(k for k, r in enumerate(off) if r["v"] < breaker.STALL_V)
    assert all(r["v"] < breaker.STALL_V for r in off[k_stop:])
    assert _longest_unreleased_standoff(off, breaker) > 2 * stall_frames, "the forced standoff missed the conditions"

    # with it: the same commands up to its first release, stall_s after the ego stopped
    first = next(k for k, r in enumerate(on) if r["acted"])
    assert all(np.array_equal(a["after"], b["after"]) for a, b in zip(on[:first], off[:first]))
    assert first >= k_stop + stall_frames - 1
    assert not np.array_equal(on[first]["after"], off[first]["after"])
    assert breaker.releases >= 1

    stall = 0
    for k, r in enumerate(on):
        stall = stall + 1 if r["v"] < breaker.STALL_V else 0
        if not r["acted"]:
            assert np.array_equal(r["after"], r["before"]), k       # the driver's command untouched
            continue
        assert _standoff_conditions(r, breaker), (k, r)              # it acts only in a standoff
        if not on[k - 1]["acted"]:
            assert stall >= stall_frames, (k, stall)                 # a release starts after stall_s at rest
        assert r["after"][CMD["brake"]] == 0.0                       # the creep replaces the pedals only
        assert r["after"][CMD["throttle"]] >= breaker.p.a_creep / MAX_ACCEL - 1e-12
        assert r["after"][[CMD["steer"], CMD["turn_signal"]]].tolist() == \
            r["before"][[CMD["steer"], CMD["turn_signal"]]].tolist()
        if k + 1 < len(on):
            assert on[k + 1]["v"] > r["v"], k                        # after it acts the ego moves
    # a standoff whose conditions hold never lasts much beyond stall_s, and the ego got further
    assert _longest_unreleased_standoff(on, breaker) <= stall_frames + 1
    assert max(r["v"] for r in on[first:]) > breaker.STALL_V
    assert on_info["route_s"] > off_info["route_s"] + 1.0


def test_the_aeb_hold_keeps_a_flickering_conflict_braked():
    """WCSACControllerParams.aeb_hold_s (the risk-constrained response): after the AEB acted, the
    throttle stays cut and at least AEB_HOLD_BRAKE applied until the AEB has been quiet for the
    hold; a conflict that flickers every other frame (noisy detections) holds the car, where
    without the hold the policy's throttle comes through on every quiet frame."""
    from stgat_hrl_ros.core.control.wcsac_controller import AEB_HOLD_BRAKE, WCSACControllerParams

    p = SACPlanner(lambda o: np.array([0.0, 1.0]), context="none", scenario="roundabout")
    p.reset(_route())
    ego = _ego(x=10.0, y=0.0, v=0.5)
    plan = p.step(0.0, ego, np.zeros(0))
    lat = np.zeros(MLP_K * MLP_OBJ_FEATS)

    def drive(hold, conflicts):
        c = WCSACController(lambda o: np.array([0.0, 0.8, 0.0]), context="mlp",
                            params=WCSACControllerParams(aeb_time=1.0, aeb_hold_s=hold))
        c.reset(_route())
        out = []
        for k, mct in enumerate(conflicts):
            risk = RiskAssessment(risk=0.0, first_conflict_time=np.inf, first_conflict_index=-1, min_distance=30.0,
                                  motion_conflict_time=mct)
            out.append(c.step(0.1 * k, ego, plan, lat, risk))
        return out

    flicker = [0.1, np.inf] * 10
    assert all(cmd[CMD["throttle"]] == 0.0 and cmd[CMD["brake"]] >= AEB_HOLD_BRAKE for cmd in drive(1.0, flicker))
    assert [cmd[CMD["throttle"]] for cmd in drive(0.0, flicker)][1::2] == [pytest.approx(0.8)] * 10
    once = drive(1.0, [0.1] + [np.inf] * 14)          # quiet after one act: held for 1 s, then the policy's
    assert all(cmd[CMD["throttle"]] == 0.0 for cmd in once[:10])
    assert all(cmd[CMD["throttle"]] == pytest.approx(0.8) for cmd in once[10:])
    with pytest.raises(ValueError, match="aeb_hold_s"):
        WCSACControllerParams(aeb_hold_s=1.0)                        # the hold needs the AEB
    with pytest.raises(ValueError, match="aeb_hold_s"):
        WCSACControllerParams(aeb_time=1.0, aeb_hold_s=-1.0)


def test_the_queue_hold_follows_only_stops_behind_a_standing_car():
    """aeb_hold_queue: the hold starts only from an AEB act whose partner stands in the ego's lane
    (RiskAssessment.motion_conflict_queued); after a stop for crossing traffic the policy has the
    pedals back on the first quiet frame."""
    from stgat_hrl_ros.core.control.wcsac_controller import WCSACControllerParams

    p = SACPlanner(lambda o: np.array([0.0, 1.0]), context="none", scenario="roundabout")
    p.reset(_route())
    ego = _ego(x=10.0, y=0.0, v=0.5)
    plan = p.step(0.0, ego, np.zeros(0))
    lat = np.zeros(MLP_K * MLP_OBJ_FEATS)

    def throttles(queued):
        c = WCSACController(lambda o: np.array([0.0, 0.8, 0.0]), context="mlp",
                            params=WCSACControllerParams(aeb_time=1.0, aeb_hold_s=1.0, aeb_hold_queue=True))
        c.reset(_route())
        out = []
        for k, mct in enumerate([0.1] + [np.inf] * 5):
            risk = RiskAssessment(min_distance=30.0, motion_conflict_time=mct, motion_conflict_queued=queued)
            out.append(float(c.step(0.1 * k, ego, plan, lat, risk)[CMD["throttle"]]))
        return out

    assert throttles(True) == [0.0] * 6                                   # behind a queued car: held
    assert throttles(False) == [0.0] + [pytest.approx(0.8)] * 5           # crossing traffic: released
    with pytest.raises(ValueError, match="aeb_hold_s > 0"):
        WCSACControllerParams(aeb_time=1.0, aeb_hold_queue=True)


def test_the_aeb_hold_option_builds_the_hold_for_the_stacks_with_the_aeb():
    from stgat_hrl_ros.drivers.registry import AEB_HOLD_S, make_driver
    from stgat_hrl_ros.ros.policy_params import stage_params

    d = make_driver("gat-hrl", scenario="fiveway", aeb_hold="queue", risk_response=True)
    assert (d.controller.p.aeb_hold_s, d.controller.p.aeb_hold_queue) == (AEB_HOLD_S, True)
    assert stage_params(d, "fiveway")["controller_node"]["wcsac"]["aeb_hold_queue"] is True
    a = make_driver("gat-hrl", scenario="fiveway", aeb_hold="always").controller.p
    assert (a.aeb_hold_s, a.aeb_hold_queue) == (AEB_HOLD_S, False)
    assert make_driver("gat-hrl", scenario="fiveway", aeb_hold="off").controller.p.aeb_hold_s == 0.0
    for name in ("gat-hrl-noaeb", "classical"):
        with pytest.raises(ValueError, match="aeb_hold applies to"):
            make_driver(name, scenario="fiveway", aeb_hold="queue")
    with pytest.raises(ValueError, match="aeb_hold must be one of"):
        make_driver("gat-hrl", scenario="fiveway", aeb_hold="sometimes")


def test_the_aeb_hold_reaches_controller_node_and_is_part_of_the_response_only():
    from stgat_hrl_ros.drivers.registry import AEB_HOLD_S, AEB_TIME_S, STALL_S, make_driver
    from stgat_hrl_ros.ros.policy_params import stage_params

    held = GatHrlStack(scenario="fiveway", aeb_time=AEB_TIME_S, stall_s=STALL_S, aeb_hold_s=1.0)
    assert stage_params(held, "fiveway")["controller_node"]["wcsac"]["aeb_hold_s"] == 1.0
    assert make_driver("gat-hrl", scenario="fiveway").controller.p.aeb_hold_s == 0.0          # in no policy
    for policy in ("gat-hrl", "gat-hrl-mapless", "hrl-mlp"):       # the risk-constrained response brings it
        p = make_driver(policy, scenario="fiveway", risk_response=True).controller.p
        assert (p.aeb_hold_s, p.aeb_hold_queue) == (AEB_HOLD_S, True), policy
    p = make_driver("gat-hrl", scenario="fiveway", risk_response=True, aeb_hold="off").controller.p
    assert p.aeb_hold_s == 0.0                                               # the response without its hold
    assert make_driver("gat-hrl-noaeb", scenario="fiveway", risk_response=True).controller.p.aeb_hold_s == 0.0


def test_a_pass_plan_is_tracked_by_the_classical_tracker_behind_the_shields():
    """A plan whose manoeuvre is "pass" (core.planning.blocked) is driven by the classical tracker,
    not the policy: the commands equal a fresh ControllerStage's on the same inputs (its speed
    controller restarted at the pass's first frame), the AEB still overrides them, and a "route"
    plan is the policy's again."""
    from dataclasses import replace

    from stgat_hrl_ros.core.control.tracker import ControllerStage
    from stgat_hrl_ros.core.control.wcsac_controller import WCSACControllerParams

    p = SACPlanner(lambda o: np.array([0.0, -0.6]), context="none", scenario="roundabout")
    p.reset(_route())
    ego = _ego(x=10.0, y=0.3, v=1.0)
    route_plan = p.step(0.0, ego, np.zeros(0))
    assert route_plan.manoeuvre == "route"
    pass_plan = replace(route_plan, manoeuvre="pass")
    lat = np.zeros(MLP_K * MLP_OBJ_FEATS)
    quiet = RiskAssessment(risk=0.0, first_conflict_time=np.inf, first_conflict_index=-1, min_distance=30.0)
    policy = np.array([0.3, -0.7, 0.0])               # brakes: what the policy did beside a standing car
    c = WCSACController(lambda o: policy, context="mlp", params=WCSACControllerParams(aeb_time=1.0))
    c.reset(_route())
    c.step(0.0, ego, route_plan, lat, quiet)           # the policy's frame before the pass
    expert = ControllerStage("stanley")
    expert.reset(_route())
    for k in range(5):
        t = 0.1 * (k + 1)
        cmd = c.step(t, ego, pass_plan, lat, quiet)
        assert np.array_equal(cmd, expert.step(t, ego, pass_plan, lat, quiet)) and c.tracking
        assert cmd[CMD["throttle"]] > 0.0 and cmd[CMD["brake"]] == 0.0     # the tracker moves on at 1 m/s
    assert np.array_equal(c.step(0.6, ego, route_plan, lat, quiet), action_to_command(policy))
    assert not c.tracking
    expert.reset()                                      # the next pass starts the tracker afresh
    for k in range(3):
        t = 0.65 + 0.1 * k
        assert np.array_equal(c.step(t, ego, pass_plan, lat, quiet), expert.step(t, ego, pass_plan, lat, quiet))
    close = RiskAssessment(risk=0.0, first_conflict_time=np.inf, first_conflict_index=-1, min_distance=30.0,
                           motion_conflict_time=0.2)
    cmd = c.step(1.0, ego, pass_plan, lat, close)
    assert cmd[CMD["throttle"]] == 0.0 and cmd[CMD["brake"]] > 0.0 and c.aeb_active   # the AEB over the tracker
    # training's actions override the plan's manoeuvre (the env drives the policy's own action)
    assert np.array_equal(c.step(1.1, ego, pass_plan, lat, quiet, action=np.array([0.0, 0.5, 0.0])),
                          action_to_command(np.array([0.0, 0.5, 0.0])))


def test_a_hold_plan_keeps_the_policys_steering_with_pedals_no_faster_than_the_trackers():
    """A plan whose manoeuvre is "hold" (core.planning.blocked: stop the room a pass needs behind a
    vehicle that may block the lane) stays the policy's, but its throttle / brake are the tracker's
    wherever the tracker asks for less acceleration: no creeping on at a standstill plan, no
    lagging behind the cap; where the policy brakes harder its pedals stand. Training's actions
    are not bounded."""
    from dataclasses import replace

    from stgat_hrl_ros.core.control.tracker import ControllerStage
    from stgat_hrl_ros.core.control.wcsac_controller import cautious_pedals

    p = SACPlanner(lambda o: np.array([0.0, -1.0]), context="none", scenario="roundabout")
    p.reset(_route())
    ego = _ego(x=10.0, y=0.0, v=2.0)
    stand = replace(p.step(0.0, ego, np.zeros(0)), manoeuvre="hold")
    stand = replace(stand, v=np.zeros_like(stand.v))          # the cap says: stop here
    lat = np.zeros(MLP_K * MLP_OBJ_FEATS)
    quiet = RiskAssessment(risk=0.0, first_conflict_time=np.inf, first_conflict_index=-1, min_distance=30.0)
    creeping = np.array([0.2, 0.1, 0.0])                      # a touch of throttle: the policy's creep
    c = WCSACController(lambda o: creeping, context="mlp")
    c.reset(_route())
    expert = ControllerStage("stanley")
    expert.reset(_route())
    for k in range(3):
        t = 0.1 * k
        cmd, ref = c.step(t, ego, stand, lat, quiet), expert.step(t, ego, stand, lat, quiet)
        assert cmd[CMD["throttle"]] == 0.0 and cmd[CMD["brake"]] == ref[CMD["brake"]] > 0.0 and c.tracking
        assert cmd[CMD["steer"]] == action_to_command(creeping)[CMD["steer"]]     # the policy steers
    hard = np.array([0.2, -1.0, 0.0])                         # the policy brakes harder: it stands
    c2 = WCSACController(lambda o: hard, context="mlp")
    c2.reset(_route())
    assert np.array_equal(c2.step(0.0, ego, stand, lat, quiet), action_to_command(hard))
    assert np.array_equal(c.step(0.3, ego, replace(stand, manoeuvre="route"), lat, quiet), action_to_command(creeping))
    assert not c.tracking
    assert np.array_equal(c.step(0.4, ego, stand, lat, quiet, action=creeping), action_to_command(creeping))
    # the pedals of the lower acceleration, steer and signal untouched
    a, b = action_to_command([0.5, 0.4, 1.0]), action_to_command([-0.5, -0.2, 0.0])
    assert np.array_equal(cautious_pedals(a, b)[[CMD["throttle"], CMD["brake"]]], b[[CMD["throttle"], CMD["brake"]]])
    assert cautious_pedals(a, b)[CMD["steer"]] == 0.5 and cautious_pedals(a, b)[CMD["turn_signal"]] == 1.0
    assert np.array_equal(cautious_pedals(b, a), b)
