"""Traffic stresses (sim/stress.py): each does what it says, is deterministic per seed, and level 0 /
no stress is the default traffic exactly."""
from types import SimpleNamespace

import numpy as np
import pytest

from stgat_hrl_ros.sim import SCENARIOS, make_env
from stgat_hrl_ros.sim.network import get_map
from stgat_hrl_ros.sim.stress import TRAFFIC_STRESSES, TrafficStress, check_traffic_levels, make_traffic_stress
from stgat_hrl_ros.sim.traffic import TrafficRoad
from stgat_hrl_ros.sim.traffic_check import run_traffic

BRAKE = np.array([0.0, 0.0, 1.0, 0.0])


def _trace(scenario, seed, stress=None, steps=80, cmd=np.array([0.0, 0.3, 0.0, 0.0])):
    env = make_env(scenario, stress=stress)
    obs, _ = env.reset(seed=seed)
    out = [np.concatenate([obs.ego, obs.objects.ravel()])]
    for _ in range(steps):
        obs, _, term, trunc, _ = env.step(cmd)
        out.append(np.concatenate([obs.ego, obs.objects.ravel()]))
        if term or trunc:
            break
    return out


def _same(a, b):
    return len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))


# ------------------------------------------------------------------ the default path
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_no_stress_and_level_zero_are_the_default_traffic(scenario):
    base = _trace(scenario, 100003)
    assert _same(base, _trace(scenario, 100003, stress={}))
    for name in TRAFFIC_STRESSES:
        assert _same(base, _trace(scenario, 100003, stress={name: 0.0})), name
    env = make_env(scenario)
    env.reset(seed=1)
    assert env.road.stress is None                     # the hooks do not run on the default path


def test_traffic_alone_level_zero_is_unchanged():
    a = run_traffic("roundabout", 30.0, seed=4)
    for name in TRAFFIC_STRESSES:
        b = run_traffic("roundabout", 30.0, seed=4, stress={name: 0.0})
        assert {k: b[k] for k in a} == a, name


def test_stress_is_deterministic_per_seed_and_varies_with_it():
    st = {"violators": 0.3, "hard_brake": 5.0, "speeders": 0.3, "stalled": 1.0}
    a = _trace("fiveway", 100007, stress=st, steps=120)
    assert _same(a, _trace("fiveway", 100007, stress=st, steps=120))
    assert not _same(a, _trace("fiveway", 100007, steps=120))
    assert not _same(a, _trace("fiveway", 100008, stress=st, steps=120))


def test_the_stress_draws_follow_the_episode_seed():
    """The same traffic (simulator seed) with the stress seeded otherwise: other speeders; the env
    seeds the stress from the episode seed."""
    def speeders(stress_seed):
        s = make_traffic_stress({"speeders": 0.5}, stress_seed)
        road = TrafficRoad(get_map("roundabout"), np.random.default_rng(3), 28, stress=s)
        road.populate()
        return s.speeders
    assert speeders(1) == speeders(1) and speeders(1) != speeders(2)
    env = make_env("roundabout", stress={"speeders": 0.5})
    sets = []
    for seed in (100000, 100001, 100000):
        env.reset(seed=seed)
        sets.append(set(env.road.stress.speeders))
    assert sets[0] == sets[2] and sets[0] != sets[1]


def test_each_stress_has_its_own_stream():
    """A speeder is the same vehicle whether or not violators are drawn too."""
    def speeders(levels):
        s = make_traffic_stress(levels, 11)
        road = TrafficRoad(get_map("roundabout"), np.random.default_rng(11), 28, stress=s)
        road.populate()
        for _ in range(300):
            road.step(0.1)
        return s.speeders, road.next_id
    (a, na), (b, nb) = speeders({"speeders": 0.3}), speeders({"speeders": 0.3, "violators": 0.5})
    n = min(na, nb)            # the violators change the traffic, so how many vehicles spawned
    assert n > 40 and {i for i in a if i < n} == {i for i in b if i < n}


def test_levels_are_checked():
    for bad in ({"violators": 1.5}, {"speeders": -0.1}, {"stalled": 2.0}, {"hard_brake": -1.0},
                {"bogus": 0.1}, {"violators": float("nan")}):
        with pytest.raises(ValueError):
            check_traffic_levels(bad)
    assert check_traffic_levels({"hard_brake": 12.0}) == {"hard_brake": 12.0}    # a rate, not a share
    with pytest.raises(ValueError):
        make_env("roundabout", stress={"violators": 3.0})


# ------------------------------------------------------------------ violators
def _crossing(level):
    """Two vehicles arriving together at a five-way crossing zone; vehicle 0 must yield to 1.
    Returns (t vehicle 0's front enters the zone, t vehicle 1's rear leaves it, collisions)."""
    smap = get_map("fiveway")
    b, a, k = 1, 5, 0          # south-arm route 1 crosses the major road's route 5 without priority
    assert smap.z_valid[b, a, k] and not smap.z_prio[b, a, k] and not smap.z_merge[b, a, k]
    road = TrafficRoad(smap, np.random.default_rng(0), 0, stress=make_traffic_stress({"violators": level}, 0))
    a0, b1 = smap.z_a0[b, a, k], smap.z_b1[b, a, k]
    s_b = smap.z_cla[b, a, k] - 25.0
    road._append(b, s_b, 8.0)
    road._append(a, smap.z_b0[b, a, k] - (a0 - s_b), 8.0)
    road.vf[:] = 1.0
    t_in = t_out = None
    for _ in range(200):
        road.step(0.1)
        ids = list(road.ids)
        if 0 in ids and t_in is None and road.s[ids.index(0)] + road.L[0] / 2 > a0:
            t_in = road.time
        if 1 in ids and t_out is None and road.s[ids.index(1)] - road.L[0] / 2 > b1:
            t_out = road.time
    return t_in, t_out, road.stats["collisions"]


def test_a_violator_enters_a_zone_it_should_yield_at():
    t_in, t_out, coll = _crossing(0.0)
    assert t_in is not None and t_out is not None and t_in > t_out and coll == 0   # yields: enters after
    t_in, t_out, _ = _crossing(1.0)
    assert t_in is not None and (t_out is None or t_in < t_out)                    # goes: enters before


@pytest.mark.parametrize("p", (0.15, 0.5))
def test_violator_share(p):
    s = make_traffic_stress({"violators": p}, 5)
    road = TrafficRoad(get_map("fiveway"), np.random.default_rng(5), 28, stress=s)
    road.populate()
    for _ in range(3000):
        road.step(0.1)
    n = road.stats["spawned"]
    assert n > 200 and abs(len(s.violators) / n - p) < 3 * np.sqrt(p * (1 - p) / n)


# ------------------------------------------------------------------ hard braking
def test_a_hard_braking_leader_decelerates_at_6_to_8():
    s = make_traffic_stress({"hard_brake": 20.0}, 2)
    road = TrafficRoad(get_map("roundabout"), np.random.default_rng(2), 28, stress=s)
    road.populate()
    seen, ends, acc = {}, [], []
    for _ in range(1200):
        v_before = dict(zip(road.ids.tolist(), road.v.tolist()))
        road.step(0.1)
        for vid, (t_end, d) in s.braking.items():
            assert 6.0 <= d <= 8.0
            seen.setdefault(vid, (road.time, t_end))
            i = np.nonzero(road.ids == vid)[0]
            if len(i) and road.v[i[0]] > 0.0 and v_before.get(vid, 0.0) > 0.0 and road.crash_t[i[0]] < 0:
                acc.append(road.a[i[0]])
        ends += [t1 - t0 for vid, (t0, t1) in seen.items() if vid not in s.braking and t1 - t0 > 0]
    assert s.counts["hard_brakes"] > 20 and len(acc) > 50
    acc = np.array(acc)
    assert np.all(acc <= -6.0 + 1e-9) and np.all(acc >= -8.0 - 1e-9)              # 6-8 m/s^2
    durations = np.array(ends)
    assert len(durations) > 10 and np.all(durations >= 1.0 - 0.11) and np.all(durations <= 2.0 + 0.11)   # 1-2 s


def test_hard_brake_rate_is_per_vehicle_and_minute():
    p = 3.0
    s = make_traffic_stress({"hard_brake": p}, 9)
    road = TrafficRoad(get_map("fiveway"), np.random.default_rng(9), 28, stress=s)
    road.populate()
    moving_min = 0.0
    for _ in range(3000):
        moving_min += np.sum((road.v > 2.0) & ~s._mask(road, s.braking)) * 0.1 / 60.0
        road.step(0.1)
    expected = p * moving_min
    assert abs(s.counts["hard_brakes"] - expected) < 4 * np.sqrt(expected)


def test_no_stress_never_brakes_beyond_the_idm_limit():
    road = TrafficRoad(get_map("roundabout"), np.random.default_rng(2), 28)
    road.populate()
    for _ in range(600):
        road.step(0.1)
        assert np.all(road.a >= -6.5 - 1e-9)


# ------------------------------------------------------------------ stalled car
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_the_stalled_car_stands_on_the_egos_route(scenario):
    for seed in (100000, 100001, 100002):
        env = make_env(scenario, stress={"stalled": 1.0}, time_limit_s=20.0)
        env.reset(seed=seed)
        road, st = env.road, env.road.stress
        i = int(np.nonzero(road.ids == st.stalled_id)[0][0])
        assert road.r[i] == road.ego_route                                  # on the ego's lane, ahead of it
        assert 25.0 <= road.s[i] - road.ego_s <= 35.0
        assert road.target == env.vehicles_target + 1
        while True:
            _, _, term, trunc, info = env.step(BRAKE)
            i = int(np.nonzero(road.ids == st.stalled_id)[0][0])
            assert road.v[i] == 0.0 and road.s[i] == st.stall_s              # it never moves
            if term or trunc:
                break
        assert info["outcome"] == "timeout" and info["stress"]["stalled"] == "deadlock"


def test_stalled_probability_per_episode():
    env = make_env("roundabout", stress={"stalled": 0.5})
    placed = []
    for seed in range(100000, 100040):
        env.reset(seed=seed)
        placed.append(env.road.stress.stalled_id is not None)
    assert 10 <= sum(placed) <= 30
    env.reset(seed=100000)
    assert (env.road.stress.stalled_id is not None) == placed[0]          # per seed


def test_stall_results():
    def run(path, outcome):
        st = TrafficStress({"stalled": 1.0}, 0)
        st.stalled_id, st.stall_s, st.stall_len = 7, 50.0, 5.0
        ego = SimpleNamespace(LENGTH=5.0, speed=0.0)
        for ego_s, v in path:
            ego.speed = v
            st.on_step(SimpleNamespace(ego=ego, ego_s=ego_s), 0.1)
        return st.stall_result(outcome)
    assert run([(30.0, 8.0), (45.0, 8.0), (56.0, 8.0)], "success") == "passed"
    assert run([(30.0, 8.0)] + [(40.0, 0.0)] * 10 + [(56.0, 3.0)], "success") == "waited"
    assert run([(30.0, 8.0)] + [(40.0, 0.0)] * 5 + [(56.0, 3.0)], "timeout") == "passed"   # 0.5 s < 1 s
    assert run([(40.0, 0.0)] * 30, "timeout") == "deadlock"
    assert run([(44.0, 2.0)], "collision") == "collision"


def test_traffic_queues_behind_the_stalled_car_without_crashing():
    res = run_traffic("fiveway", 120.0, seed=3, stress={"stalled": 1.0})
    assert res["stress_report"]["stalled"] == "placed" and res["collisions"] == 0


# ------------------------------------------------------------------ speeders
def test_speeders_drive_30_percent_above_the_limit():
    smap = get_map("roundabout")
    s = make_traffic_stress({"speeders": 0.3}, 1)
    road = TrafficRoad(smap, np.random.default_rng(1), 28, stress=s)
    road.populate()
    vmax = {}
    for _ in range(1500):
        road.step(0.1)
        for vid, v in zip(road.ids.tolist(), road.v.tolist()):
            vmax[vid] = max(vmax.get(vid, 0.0), v)
    sp = [vmax[i] for i in s.speeders if i in vmax]
    other = [v for i, v in vmax.items() if i not in s.speeders]
    lim = smap.speed_limit
    assert len(sp) > 20
    # the speeders not held up by a leader reach 1.3 x the limit on the arms (13 m/s)
    assert np.percentile(sp, 75) == pytest.approx(1.3 * lim, rel=0.01)
    assert max(sp) <= 1.3 * lim + 1e-6
    assert max(other) <= lim + 1e-6                                          # the others keep the limit
    n = road.stats["spawned"]
    assert abs(len(s.speeders) / n - 0.3) < 4 * np.sqrt(0.3 * 0.7 / n)
