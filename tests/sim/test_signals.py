"""Turn signals of the traffic (sim/signals.py) and the observation's intent option:
the indicator is on from signal_distance_m before the junction entry through the turn and off
elsewhere, the never / wrong shares hold on a seeded population, the observation carries the
signal (not the route) unless intent="oracle", and the traffic drives the same under every
intent. The *_mutation tests break the signal logic and check that the checks here notice."""
import numpy as np
import pytest

from stgat_hrl_ros.core.types import OBJ
from stgat_hrl_ros.sim import make_env
from stgat_hrl_ros.sim import signals as sig
from stgat_hrl_ros.sim.network import get_map
from stgat_hrl_ros.sim.simple_driver import LaneKeepDriver

SCENARIOS = ("roundabout", "fiveway")


def _trace(scenario, seed, steps=150, **kw):
    """Per frame: (objects, route index, arc length s) of the observed vehicles."""
    env = make_env(scenario, **kw)
    obs, info = env.reset(seed=seed)
    drv = LaneKeepDriver()
    drv.reset(info["route"], seed)
    out = []
    for _ in range(steps):
        obs, _, term, trunc, info = env.step(drv.act(obs))
        road = env.road
        col = {int(i): k for k, i in enumerate(road.ids)}
        k = np.array([col[int(i)] for i in obs.objects[:, OBJ["id"]]], dtype=np.int64)
        out.append((obs.objects.copy(), road.r[k].copy(), road.s[k].copy()))
        if term or trunc:
            break
    return env, out


def check_honest_signals(env, trace):
    """Every observed vehicle shows its route's turn inside [junction entry - distance, exit arm)
    and 0 outside (all vehicles honest)."""
    smap, d = env.smap, env.signals.params.distance_m
    seen_on = 0
    for objs, r, s in trace:
        j0 = np.array([smap.routes[x].junction_s[0] for x in r])
        j1 = np.array([smap.routes[x].junction_s[1] for x in r])
        inside = (s >= j0 - d) & (s < j1)
        want = np.where(inside, smap.route_turn[r], 0.0)
        assert np.array_equal(objs[:, OBJ["turn_signal"]], want)
        seen_on += int(np.count_nonzero(want))
    assert seen_on > 0, "no vehicle signalled: the trace checks nothing"


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_signal_on_before_the_turn_and_off_elsewhere(scenario):
    env, trace = _trace(scenario, 3)
    check_honest_signals(env, trace)
    # some turning vehicle was seen with its indicator still off (the oracle would have shown it)
    assert any(np.any((env.smap.route_turn[r] != 0) & (objs[:, OBJ["turn_signal"]] == 0)) for objs, r, _ in trace)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_window_starts_distance_before_junction_entry_and_conflicts(scenario):
    smap = get_map(scenario)
    ts = sig.TurnSignals(smap, sig.SignalParams(distance_m=35.0))
    for r in smap.routes:
        assert ts.s_on[r.index] == pytest.approx(r.junction_s[0] - 35.0)
        assert ts.s_off[r.index] == pytest.approx(r.junction_s[1])
        # on before the first conflict zone, with at least the distance to spare
        assert smap.clusters[r.index][0][0] - ts.s_on[r.index] >= 35.0
        ri = np.full(5, r.index)
        s = np.array([ts.s_on[r.index] - 0.01, ts.s_on[r.index], r.junction_s[0] + 1.0,
                      r.junction_s[1] - 0.01, r.junction_s[1]])
        got = ts.observe(ri, s, np.arange(5))
        assert np.array_equal(got, np.array([0, 1, 1, 1, 0]) * float(r.turn))


def test_sign_convention_matches_route_turn_and_ego():
    # -1 right, +1 left everywhere: a roundabout's first exit is a right turn, the five-way's
    # +108 deg movement a left one
    rb, fw = get_map("roundabout"), get_map("fiveway")
    first_exit = [r for r in rb.routes if (r.exit_arm - r.entry_arm) % 4 == 1]
    assert first_exit and all(r.turn == -1 for r in first_exit)
    assert all(r.turn == (1 if r.turn_angle > 0 else -1) for r in fw.routes)


def _population(never, wrong, n=20000, key=12345, scenario="fiveway"):
    smap = get_map(scenario)
    ts = sig.TurnSignals(smap, sig.SignalParams(never_share=never, wrong_share=wrong))
    ts.reset(key)
    return ts, np.arange(n)


def check_shares(ts, ids, never, wrong):
    beh = ts.behaviour(ids)
    n = len(ids)
    for cls, p in ((sig.NEVER, never), (sig.WRONG, wrong), (sig.HONEST, 1 - never - wrong)):
        k = int(np.count_nonzero(beh == cls))
        tol = 4.5 * np.sqrt(n * p * (1 - p)) + 1
        assert abs(k - n * p) <= tol, (cls, k, n * p)
    return beh


@pytest.mark.parametrize("never,wrong", [(0.0, 0.0), (0.2, 0.1), (0.05, 0.3), (1.0, 0.0), (0.0, 1.0)])
def test_never_and_wrong_shares_on_a_seeded_population(never, wrong):
    ts, ids = _population(never, wrong)
    beh = check_shares(ts, ids, never, wrong)
    # what they show inside their window: honest -> turn, never -> 0, wrong -> another direction
    smap = get_map("fiveway")
    routes = ids % len(smap.routes)
    s = np.array([ts.s_on[r] + 1.0 for r in routes])
    shown = ts.observe(routes, s, ids)
    turn = ts.turn[routes]
    assert np.array_equal(shown[beh == sig.HONEST], turn[beh == sig.HONEST])
    assert np.all(shown[beh == sig.NEVER] == 0)
    w = beh == sig.WRONG
    assert np.all(shown[w] != turn[w]) and np.all(shown[w] != 0)
    # ...and nobody shows anything outside the window
    assert np.all(ts.observe(routes, s - 2.0, ids) == 0)


def test_wrong_signal_of_straight_vehicles_is_left_or_right():
    ts, ids = _population(0.0, 1.0, scenario="roundabout")
    smap = get_map("roundabout")
    straight = np.array([r.index for r in smap.routes if r.turn == 0])
    routes = straight[ids % len(straight)]
    shown = ts.observe(routes, ts.s_on[routes] + 1.0, ids)
    left = np.count_nonzero(shown == 1)
    assert np.all(np.abs(shown) == 1) and abs(left - len(ids) / 2) < 4.5 * np.sqrt(len(ids) / 4)


def test_behaviour_is_fixed_per_episode_seed_and_varies_between_seeds():
    env = make_env("fiveway", never_signal_share=0.3, wrong_signal_share=0.2)
    ids = np.arange(500)
    env.reset(seed=7)
    a = env.signals.behaviour(ids)
    env.reset(seed=8)
    b = env.signals.behaviour(ids)
    env.reset(seed=7)
    assert np.array_equal(env.signals.behaviour(ids), a)
    assert np.count_nonzero(a != b) > 100
    other = make_env("fiveway", never_signal_share=0.3, wrong_signal_share=0.2)
    other.reset(seed=7)
    assert np.array_equal(other.signals.behaviour(ids), a)


def test_signal_parameters_are_checked():
    with pytest.raises(ValueError, match="intent"):
        make_env("fiveway", intent="telepathy")
    for kw in ({"never_signal_share": 1.2}, {"wrong_signal_share": -0.1},
               {"never_signal_share": 0.6, "wrong_signal_share": 0.5}, {"signal_distance_m": -1.0}):
        with pytest.raises(ValueError):
            make_env("fiveway", **kw)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_observation_carries_the_signal_unless_oracle(scenario):
    traces = {i: _trace(scenario, 5, steps=120, intent=i)[1] for i in ("signal", "oracle", "none")}
    smap = get_map(scenario)
    kin = [c for c in range(len(OBJ)) if c != OBJ["turn_signal"]]
    n_diff = 0
    for (so, sr, ss), (oo, orr, os_), (no, _, _) in zip(traces["signal"], traces["oracle"], traces["none"]):
        # the traffic drove the same: same vehicles, same states, same route progress
        assert np.array_equal(so[:, kin], oo[:, kin]) and np.array_equal(so[:, kin], no[:, kin])
        assert np.array_equal(sr, orr) and np.array_equal(ss, os_)
        assert np.array_equal(oo[:, OBJ["turn_signal"]], smap.route_turn[orr])
        assert np.all(no[:, OBJ["turn_signal"]] == 0)
        n_diff += int(np.count_nonzero(so[:, OBJ["turn_signal"]] != oo[:, OBJ["turn_signal"]]))
    assert len(traces["signal"]) == len(traces["oracle"]) == len(traces["none"])
    assert n_diff > 0, "the signal never differed from the route: it is the oracle"


def test_never_signalling_population_shows_nothing():
    _, trace = _trace("roundabout", 4, steps=80, never_signal_share=1.0)
    assert all(np.all(objs[:, OBJ["turn_signal"]] == 0) for objs, _, _ in trace)


# ------------------------------------------------------------------------------ mutation checks
def test_mutation_always_on_is_caught(monkeypatch):
    monkeypatch.setattr(sig.TurnSignals, "window", lambda self, r, s: np.ones(len(np.atleast_1d(r)), bool))
    env, trace = _trace("fiveway", 3, steps=60)
    with pytest.raises(AssertionError):
        check_honest_signals(env, trace)


def test_mutation_off_through_the_turn_is_caught(monkeypatch):
    orig = sig.TurnSignals.window

    def until_junction(self, r, s):   # switches off at the junction entry instead of the exit arm
        r = np.asarray(r, dtype=np.int64)
        return orig(self, r, s) & (np.asarray(s) < self.s_on[r] + self.params.distance_m)

    monkeypatch.setattr(sig.TurnSignals, "window", until_junction)
    env, trace = _trace("fiveway", 3, steps=150)
    with pytest.raises(AssertionError):
        check_honest_signals(env, trace)


def test_mutation_oracle_behind_signal_is_caught(monkeypatch):
    from stgat_hrl_ros.sim import env as env_mod

    monkeypatch.setattr(env_mod.ScenarioEnv, "_intent", lambda self, road, sel: self.smap.route_turn[road.r[sel]])
    with pytest.raises(AssertionError):
        test_observation_carries_the_signal_unless_oracle("fiveway")


def test_mutation_shares_ignored_is_caught(monkeypatch):
    monkeypatch.setattr(sig.TurnSignals, "behaviour", lambda self, ids: np.zeros(len(ids), np.int64))
    ts, ids = _population(0.2, 0.1)
    with pytest.raises(AssertionError):
        check_shares(ts, ids, 0.2, 0.1)
