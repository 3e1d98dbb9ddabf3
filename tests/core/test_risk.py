"""SAT overlap on hand-made box pairs, exact box distance, and the risk penalty."""

import numpy as np
import pytest

from stgat_hrl_ros.core.risk import RiskParams, assess_risk, obb_corners, obb_distance, obb_overlap, obb_sat_gap

Q = np.pi / 4


def box(x, y, yaw=0.0, L=4.0, W=2.0):
    return np.array([x, y, yaw, L, W], dtype=float)


@pytest.mark.parametrize("a,b,expected", [
    (box(0, 0), box(4.0, 0), True),                 # touching end to end
    (box(0, 0), box(4.01, 0), False),
    (box(0, 0), box(0, 2.0), True),                 # touching side by side
    (box(0, 0), box(0, 2.01), False),
    (box(0, 0, L=10, W=10), box(1, 1), True),       # containment
    (box(1, 1), box(0, 0, L=10, W=10), True),
    (box(0, 0), box(1.0, 0.5, yaw=0.3), True),      # plain overlap
])
def test_sat_axis_aligned_cases(a, b, expected):
    assert bool(obb_overlap(a, b)) is expected
    assert bool(obb_overlap(b, a)) is expected


def test_rotated_45_diamond_corner():
    # unit-square diamond (rotated 45 deg), corner reaches sqrt(2)/2 from its centre
    a = box(0, 0, L=2, W=2)                         # edge at x = 1
    h = np.sqrt(2) / 2
    assert obb_overlap(a, box(1 + h - 1e-6, 0, yaw=Q, L=1, W=1))
    assert not obb_overlap(a, box(1 + h + 1e-6, 0, yaw=Q, L=1, W=1))


def test_separated_only_along_a_non_coordinate_axis():
    # two 45-deg boxes side by side along the diagonal: their AABBs overlap, the boxes do not
    a = box(0, 0, yaw=Q, L=6, W=1)
    n = np.array([-np.sin(Q), np.cos(Q)])           # a's left normal, a diagonal direction
    b_sep = np.concatenate([1.2 * n, [Q, 6, 1]])    # 1.2 m apart centre to centre, width 1 -> 0.2 m gap
    b_hit = np.concatenate([0.9 * n, [Q, 6, 1]])
    ca, cb = obb_corners(a), obb_corners(b_sep)
    assert ca[:, 0].max() > cb[:, 0].min() and ca[:, 1].max() > cb[:, 1].min()   # AABBs overlap
    assert not obb_overlap(a, b_sep)
    assert obb_overlap(a, b_hit)
    assert obb_sat_gap(a, b_sep) == pytest.approx(0.2)
    assert obb_distance(a, b_sep) == pytest.approx(0.2)


def test_crossing_t_shape_and_broadcast():
    a = box(0, 0, L=10, W=1)
    b = box(0, 3, yaw=np.pi / 2, L=4, W=1)          # bottom end at y=1, a's top at 0.5
    assert not obb_overlap(a, b)
    assert obb_distance(a, b) == pytest.approx(0.5)
    # broadcast (3,) x (1,) over leading dims
    bs = np.stack([box(0, y, yaw=np.pi / 2, L=4, W=1) for y in (2.4, 2.6, 10)])
    assert obb_overlap(bs, a[None]).tolist() == [True, False, False]


def test_obb_distance_corner_to_corner():
    a = box(0, 0, L=2, W=2)
    b = box(4, 4, L=2, W=2)                          # corners (1,1) and (3,3)
    assert obb_distance(a, b) == pytest.approx(2 * np.sqrt(2))
    assert obb_sat_gap(a, b) == pytest.approx(2.0)   # SAT gap is a lower bound
    assert obb_distance(a, box(0.5, 0, L=2, W=2)) == 0.0


def straight(x0, v, T=30, dt=0.1, y=0.0, yaw=0.0):
    t = dt * np.arange(1, T + 1)
    return np.stack([x0 + v * t * np.cos(yaw), y + v * t * np.sin(yaw), np.full(T, yaw)], -1)


def test_no_conflict():
    ego = straight(0, 10)
    pred = straight(0, 10, y=5.0)[None]              # parallel, 5 m to the left
    r = assess_risk(ego, (4.5, 1.8), pred, np.array([[4.5, 1.8]]))
    assert r.risk == 0 and not r.conflict
    assert r.first_conflict_time == np.inf and r.first_conflict_index == -1
    assert r.min_distance == pytest.approx(5.0)
    assert r.min_gap == pytest.approx(3.2)


def test_head_on_conflict_time_and_value():
    ego = straight(0, 10)                             # ego at x = 1..30
    pred = straight(40, 10, yaw=np.pi)[None]            # oncoming, x = 39..10, closing at 20 m/s
    r = assess_risk(ego, (4.0, 2.0), pred, np.array([[4.0, 2.0]]), ids=np.array([17]),
                    params=RiskParams(time_decay_s=np.inf))
    # contact when the centre gap = 4 m: 40 - 20 t = 4 -> t = 1.8 s
    assert r.first_conflict_time == pytest.approx(1.8)
    assert r.first_conflict_step == 17
    assert r.first_conflict_id == 17 and r.first_conflict_index == 0
    assert r.risk == pytest.approx(1 / 38.0)           # 1 / centre distance at the first step
    assert r.per_step_cost[16] == 0 and r.per_step_cost[17] == pytest.approx(1 / 38.0)
    r2 = assess_risk(ego, (4.0, 2.0), pred, np.array([[4.0, 2.0]]))  # default tau = 3 s discount
    assert r2.risk == pytest.approx(np.exp(-1.8 / 3.0) / 38.0)


def test_risk_grows_as_distance_shrinks():
    sizes = np.array([[4.0, 2.0]])
    risks = []
    for gap in (30.0, 20.0, 10.0, 5.0):
        ego = straight(0, 10)
        pred = straight(gap, 0.0)[None]                # stopped car ahead at `gap`
        risks.append(assess_risk(ego, (4.0, 2.0), pred, sizes, params=RiskParams(time_decay_s=np.inf)).risk)
    assert all(b > a > 0 for a, b in zip(risks, risks[1:])), risks
    # floor at 1 m
    r = assess_risk(straight(0, 0.0), (4, 2), straight(0.5, 0.0)[None], sizes).risk
    assert r == pytest.approx(np.exp(-0.1 / 3.0) / 1.0)


def test_margin_and_valid_mask():
    ego = straight(0, 10)
    pred = straight(0, 10, y=2.5)[None]               # 0.5 m lateral clearance
    sizes = np.array([[4.0, 2.0]])
    assert assess_risk(ego, (4, 2), pred, sizes).risk == 0
    assert assess_risk(ego, (4, 2), pred, sizes, margin=0.6).first_conflict_time == pytest.approx(0.1)
    hit = straight(20, 0.0)[None]
    valid = np.ones((1, 30), bool)
    valid[0, 10:] = False                              # prediction ends before the contact at ~1.6 s
    bad = hit.copy()
    bad[0, 10:] = np.nan
    r = assess_risk(ego, (4, 2), bad, sizes, valid=valid)
    assert r.risk == 0 and r.min_distance == pytest.approx(20 - 10 * 1.0)
    with pytest.raises(ValueError, match="NaN"):
        assess_risk(ego, (4, 2), bad, sizes)


def test_first_conflict_picks_earliest_agent():
    ego = straight(0, 10)
    far = straight(25, 0.0)                            # hit at ~2.1 s
    near = straight(12, 0.0, y=0.5)                    # hit at ~0.8 s
    r = assess_risk(ego, (4, 2), np.stack([far, near]), np.array([[4, 2], [4, 2]]), ids=np.array([3, 9]))
    assert r.first_conflict_id == 9 and r.first_conflict_time == pytest.approx(0.8)
    assert r.agent_risk[1] > r.agent_risk[0] > 0


def test_shapes_refused_and_empty():
    ego = straight(0, 10)
    r = assess_risk(ego, (4, 2), np.zeros((0, 30, 3)), np.zeros((0, 2)))
    assert r.risk == 0 and r.min_distance == np.inf and r.per_step_cost.shape == (30,)
    with pytest.raises(ValueError, match="pred"):
        assess_risk(ego, (4, 2), np.zeros((1, 20, 3)), np.ones((1, 2)))
    with pytest.raises(ValueError, match="ego_plan"):
        assess_risk(ego[:, :2], (4, 2), np.zeros((1, 30, 3)), np.ones((1, 2)))
    with pytest.raises(ValueError, match="sizes"):
        assess_risk(ego, (4, 2), np.zeros((1, 30, 3)), np.ones((2, 2)))
    with pytest.raises(ValueError, match="d_floor"):
        RiskParams(d_floor_m=0)


def test_32_agents_30_steps_at_once_equal_one_agent_at_a_time():
    """The vectorised sweep over agents x horizon gives what each agent alone gives: the risk is
    the largest single-agent risk and the first conflict the earliest one (its speed is measured by
    benchmarks, not here)."""
    rng = np.random.default_rng(1)
    ego = straight(0, 10)
    pred = np.concatenate([rng.uniform(-30, 30, (32, 30, 2)), rng.uniform(-3, 3, (32, 30, 1))], -1)
    sizes = np.tile([4.5, 1.9], (32, 1))
    for margin in (0.0, 1.0):
        both = assess_risk(ego, (4.5, 1.9), pred, sizes, margin=margin)
        one = [assess_risk(ego, (4.5, 1.9), pred[i:i + 1], sizes[i:i + 1], margin=margin) for i in range(32)]
        assert both.conflict and both.risk == pytest.approx(max(r.risk for r in one))
        assert both.first_conflict_time == min(r.first_conflict_time for r in one)
        assert np.allclose(both.agent_risk, [r.risk for r in one])


def test_margin_is_euclidean_not_square_corners():
    ego = np.zeros((1, 3))
    ego_size = (2.0, 2.0)                               # corners at (+-1, +-1)
    d = 1.2                                             # corner-to-corner gap along the diagonal
    off = 2.0 + d / np.sqrt(2)
    pred = np.array([[[off, off, 0.0]]])
    sizes = np.array([[2.0, 2.0]])
    assert obb_distance(box(0, 0, L=2, W=2), box(off, off, L=2, W=2)) == pytest.approx(d)
    # an inflated rectangle (1 m per side) would overlap here; the exact margin test does not
    assert not assess_risk(ego, ego_size, pred, sizes, margin=1.0).conflict
    assert assess_risk(ego, ego_size, pred, sizes, margin=1.25).conflict


def _graph(objects):
    """A one-frame Graph: row 0 the ego at the origin heading +x, then (id, x, y, yaw, speed) rows."""
    from stgat_hrl_ros.core.perception.features import FEAT, N_FEATURES, Graph

    feats = np.zeros((1, 1 + len(objects), N_FEATURES))
    for k, (_, x, y, yaw, v) in enumerate(objects, start=1):
        feats[0, k, [FEAT["x"], FEAT["y"], FEAT["yaw"], FEAT["vx"], FEAT["vy"]]] = \
            x, y, yaw, v * np.cos(yaw), v * np.sin(yaw)
    return Graph(t=0.0, ids=np.array([-1] + [o[0] for o in objects], dtype=np.int64), feats=feats,
                 mask=np.ones((1, 1 + len(objects)), bool), sizes=np.tile([4.5, 1.9], (1 + len(objects), 1)))


def _ego_state(v=2.0):
    from stgat_hrl_ros.core.types import EGO, EGO_FIELDS

    e = np.zeros(len(EGO_FIELDS))
    e[EGO["speed"]], e[EGO["vx"]], e[EGO["length"]], e[EGO["width"]] = v, v, 4.5, 1.9
    return e


def test_standing_ahead_is_the_car_ahead_in_a_queue_not_crossing_or_moving_traffic():
    from stgat_hrl_ros.core.risk import standing_ahead

    g = _graph([(7, 8.0, 0.4, 0.1, 0.3),              # ahead in the lane, same heading, standing: a queue
                (8, 8.0, 0.0, np.pi / 2, 0.0),        # ahead but across the lane (a crossing car, stopped)
                (9, 8.0, 0.0, 0.0, 6.0),              # ahead, same heading, moving
                (10, -8.0, 0.0, 0.0, 0.0),            # behind
                (11, 8.0, 3.5, 0.0, 0.0)])            # standing in the lane beside
    ego = _ego_state()
    assert standing_ahead(ego, g, 7)
    assert not any(standing_ahead(ego, g, i) for i in (8, 9, 10, 11))
    assert not standing_ahead(ego, g, 12) and not standing_ahead(ego, g, -1) and not standing_ahead(ego, None, 7)


def test_the_risk_stage_marks_an_aeb_conflict_with_a_queued_car():
    """RiskStage (motion_check) names the AEB's partner (aeb_conflict) and sets
    motion_conflict_queued when it stands in the ego's lane ahead; a car standing across the
    ego's path (waiting in a junction) conflicts as much and is not a queue."""
    from stgat_hrl_ros.core.planning.trajectory import PlannedTrajectory
    from stgat_hrl_ros.core.prediction.stage import Prediction
    from stgat_hrl_ros.core.risk import RiskStage, aeb_conflict

    ego = _ego_state(v=2.0)
    times = 0.1 * np.arange(31)
    plan = PlannedTrajectory(t0=0.0, times=times, xy=np.stack([2.0 * times, 0.0 * times], -1),
                             yaw=np.zeros(31), v=np.full(31, 2.0))
    stage = RiskStage(motion_check=True)
    for car, queued in (((7, 5.0, 0.0, 0.0, 0.0), True), ((8, 5.0, 0.0, np.pi / 2, 0.0), False)):
        g = _graph([car])
        t_hit, oid = aeb_conflict(ego, g)
        assert t_hit < 1.0 and oid == car[0]
        pred = Prediction(t=0.0, ids=g.ids[1:], traj=np.tile(np.array(car[1:4], float), (1, 30, 1)),
                          sizes=g.sizes[1:].astype(float))
        out = stage.step(plan, pred, ego, g)
        assert out.motion_conflict_time < 1.0 and out.motion_conflict_queued is queued
    assert aeb_conflict(ego, _graph([(9, -20.0, 0.0, 0.0, 0.0)])) == (np.inf, -1)     # nothing in the way
    assert RiskStage().step(plan, pred, ego, g).motion_conflict_queued is False        # no motion check


def test_route_poses_follow_the_route_at_a_brisk_start_capped_at_the_crossing_speed():
    """route_poses: along the route's centre line (here a right-angle turn), speed rising from v
    at A_CROSS to V_CROSS (kept when the ego is faster); headings those of the line."""
    from stgat_hrl_ros.core.frenet import FrenetFrame
    from stgat_hrl_ros.core.risk import A_CROSS, CROSS_STEPS, V_CROSS, route_poses

    line = np.concatenate([np.stack([np.arange(0.0, 20.0), np.zeros(20)], 1),
                           np.stack([np.full(30, 20.0), np.arange(0.0, 30.0)], 1)])
    frame = FrenetFrame(line)
    p = route_poses(frame, 5.0, 3.0)
    assert p.shape == (CROSS_STEPS, 3)
    step = np.hypot(*np.diff(p[:, :2], axis=0).T)
    t_up = (V_CROSS - 3.0) / A_CROSS
    assert step[5] == pytest.approx((3.0 + A_CROSS * 0.65) * 0.1, rel=1e-6)   # accelerating (t = 0.6 .. 0.7 s)
    assert step[-1] == pytest.approx(V_CROSS * 0.1, rel=1e-6) and t_up < CROSS_STEPS * 0.1
    d_end = 5.0 + 3.0 * t_up + 0.5 * A_CROSS * t_up ** 2 + V_CROSS * (CROSS_STEPS * 0.1 - t_up)
    assert np.allclose(p[-1, :2], frame.point_at(d_end)) and d_end > 20.0 and p[-1, 0] == pytest.approx(20.0)
    assert p[-1, 2] == pytest.approx(np.pi / 2, abs=0.05)                   # heading up the second leg
    slow = route_poses(frame, 5.0, 0.0, steps=40)                            # from a stop: 12 m in 4 s
    assert np.allclose(slow[-1, :2], frame.point_at(5.0 + 0.5 * A_CROSS * 4.0 ** 2))


def test_crossing_time_inverts_the_crossing_motion():
    """crossing_time(d, v): when route_poses' motion has covered d [m] from speed v."""
    from stgat_hrl_ros.core.frenet import FrenetFrame
    from stgat_hrl_ros.core.risk import crossing_time, route_poses

    assert crossing_time(12.0, 0.0) == pytest.approx(4.0)                     # 0.5 * 1.5 * 4^2 = 12 m
    assert crossing_time(24.0, 0.0) == pytest.approx(4.0 + 2.0)               # then 12 m at 6 m/s
    assert crossing_time(18.0, 9.0) == pytest.approx(2.0)                     # faster than V_CROSS: kept
    assert crossing_time(-3.0, 5.0) == 0.0
    frame = FrenetFrame(np.stack([np.arange(0.0, 100.0), np.zeros(100)], 1))
    for v in (0.0, 2.0, 5.0):
        p = route_poses(frame, 0.0, v, steps=60)
        k = 37                                                                # pose k is at t = 3.8 s
        assert crossing_time(p[k, 0], v) == pytest.approx(0.1 * (k + 1), abs=1e-9)
    fast = route_poses(frame, 0.0, 9.0, steps=5)
    assert np.allclose(np.hypot(*np.diff(fast[:, :2], axis=0).T), 0.9)       # faster than V_CROSS: kept


def test_the_crossing_check_sees_a_car_the_ego_meets_only_by_going_on_into_the_junction():
    """RiskStage(crossing_check): a car that crosses the ego's route 12 m ahead in 3.5 s (beyond
    the predictor's 3 s: the constant-velocity boxes cover the check's horizon) meets the ego going on
    at A_CROSS from the stop line (crossing_conflict_time), while the AEB's motion check at the
    1 m/s^2 launch and the standing plan see nothing; without a route, or without the check, the
    time stays inf."""
    from stgat_hrl_ros.core.planning.trajectory import PlannedTrajectory
    from stgat_hrl_ros.core.prediction import kinematic
    from stgat_hrl_ros.core.prediction.stage import Prediction
    from stgat_hrl_ros.core.risk import RiskStage
    from stgat_hrl_ros.core.types import Route

    ego = _ego_state(v=0.0)
    times = 0.1 * np.arange(31)
    plan = PlannedTrajectory(t0=0.0, times=times, xy=np.zeros((31, 2)), yaw=np.zeros(31), v=np.zeros(31))
    g = _graph([(5, 12.0, -35.0, np.pi / 2, 10.0)])     # from the right, 35 m away at 10 m/s
    cv = kinematic.PREDICTORS["cv"](g.feats, g.mask, T_f=30, dt=0.1)[1:]
    pred = Prediction(t=0.0, ids=g.ids[1:], traj=cv, sizes=g.sizes[1:].astype(float))
    route = Route(centerline=np.stack([np.arange(-10.0, 80.0), np.zeros(90)], 1), lane_width=3.5, speed_limit=10.0,
                  route_id=0, turn=0, entry="west", exit="east")
    stage = RiskStage(motion_check=True, crossing_check=True)
    stage.reset(route)
    out = stage.step(plan, pred, ego, g)
    assert 3.0 < out.crossing_conflict_time < 4.0 and out.crossing_conflict_standing is False
    assert out.motion_conflict_time == np.inf and out.first_conflict_time == np.inf
    waiting = _graph([(6, 14.0, 1.0, 0.3, 0.2)])        # a car standing on the way through, 14 m on
    stage.reset(route)
    blocked = stage.step(plan, Prediction(t=0.0, ids=np.zeros(0, np.int64), traj=np.zeros((0, 30, 3)),
                                          sizes=np.zeros((0, 2))), ego, waiting)
    assert blocked.crossing_conflict_time == np.inf                  # no predicted object: nothing checked
    pw = Prediction(t=0.0, ids=waiting.ids[1:], traj=np.tile(np.array([14.0, 1.0, 0.3]), (1, 30, 1)),
                    sizes=waiting.sizes[1:].astype(float))
    blocked = stage.step(plan, pw, ego, waiting)
    assert blocked.crossing_conflict_time < 4.0 and blocked.crossing_conflict_standing is True
    stage.reset(None)
    assert stage.step(plan, pred, ego, g).crossing_conflict_time == np.inf
    plain = RiskStage(motion_check=True)
    plain.reset(route)
    assert plain.step(plan, pred, ego, g).crossing_conflict_time == np.inf and plain.needs_graph
    assert RiskStage(crossing_check=True).needs_graph


def test_the_crossing_horizon_covers_a_junction_crossed_from_a_standstill_and_the_gap():
    """The YieldGate releases the ego when the crossing check finds no conflict within its horizon,
    so the horizon must reach past the gate's limit: the rear out of a five-way run of yield zones
    (about 30 m, plus the car) from a standstill, and the gate's gap after it (FINDINGS 30)."""
    from stgat_hrl_ros.core.risk import CROSS_STEPS, crossing_time
    from stgat_hrl_ros.core.types import DT
    from stgat_hrl_ros.drivers.registry import YIELD_GATE_S

    assert crossing_time(30.0 + 5.0, 0.0) + YIELD_GATE_S <= CROSS_STEPS * DT
