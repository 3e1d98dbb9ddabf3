"""core/anomaly.py: a vehicle that does not move as predicted gets its constant-velocity boxes
checked by the risk module too; one that moves as predicted changes nothing."""
import numpy as np
import pytest

from stgat_hrl_ros.core.anomaly import AnomalyGuard, AnomalyParams
from stgat_hrl_ros.core.perception.features import GraphHistory
from stgat_hrl_ros.core.planning.trajectory import PlannedTrajectory
from stgat_hrl_ros.core.prediction.stage import Prediction
from stgat_hrl_ros.core.risk import RiskStage
from stgat_hrl_ros.core.types import DT, EGO, EGO_FIELDS, OBJ, OBJ_FIELDS, T_F


def _ego():
    e = np.zeros(len(EGO_FIELDS))
    e[EGO["length"]], e[EGO["width"]] = 5.0, 2.0
    return e


def _car(vid, x, y, vy):
    row = np.zeros(len(OBJ_FIELDS))
    for k, v in dict(id=vid, x=x, y=y, yaw=np.sign(vy) * np.pi / 2 if vy else 0.0, vy=vy, length=5.0,
                     width=2.0).items():
        row[OBJ[k]] = v
    return row


def _plan(t):
    """The ego drives east from the origin at 6 m/s: through (12, 0) at 2 s."""
    times = np.arange(T_F + 1) * DT
    return PlannedTrajectory(t0=t, times=times, xy=np.stack([6.0 * times, 0 * times], 1), yaw=0 * times,
                             v=np.full(len(times), 6.0))


def _prediction(t, graph, stops: bool):
    """A predictor's output: each car at constant velocity, or (stops=True) as if it stopped where it is
    (what a predictor expects of a car at its give-way line)."""
    rows = np.arange(1, len(graph.ids))
    now = graph.feats[-1, rows]
    k = np.arange(1, T_F + 1)[None, :, None] * DT
    vel = np.zeros_like(now[:, None, :2]) if stops else now[:, None, 3:5]
    xy = now[:, None, :2] + vel * k
    traj = np.concatenate([xy, np.broadcast_to(now[:, None, 2:3], xy.shape[:2] + (1,))], -1)
    return Prediction(t=t, ids=graph.ids[rows].copy(), traj=traj, sizes=graph.sizes[rows].astype(float))


def _drive(stops: bool, guard: bool, frames: int = 16, params=AnomalyParams()):
    """A car 40 m north of the ego's path at x = 12 m, driving south at 10 m/s (it crosses y = 0 at
    4 s); frame by frame the risk stage's assessment."""
    h = GraphHistory()
    stage = RiskStage(motion_check=False, anomaly=params if guard else None)
    out = []
    for n in range(frames):
        t = n * DT
        h.push(t, _ego(), _car(7, 12.0, 40.0 - 10.0 * t, -10.0)[None])
        g = h.graph()
        risk = stage.step(_plan(t), _prediction(t, g, stops), _ego(), g)
        out.append((risk, stage.guard.active(t) if guard else ()))
    return out, stage


def test_a_vehicle_that_moves_as_predicted_changes_nothing():
    with_guard, st = _drive(stops=False, guard=True)
    without, _ = _drive(stops=False, guard=False)
    for (a, active), (b, _) in zip(with_guard, without):
        assert a.risk == b.risk and a.first_conflict_time == b.first_conflict_time
        assert active == ()
    assert max(st.guard.scores.values()) < 1e-6
    assert without[-1][0].risk > 0          # the crossing is a conflict the predictor sees


def test_a_vehicle_that_does_not_stop_as_predicted_is_checked_at_constant_velocity():
    without, _ = _drive(stops=True, guard=False)
    with_guard, st = _drive(stops=True, guard=True)
    assert all(a.risk == 0.0 for a, _ in without)          # the predictor has it stop: no conflict
    h = AnomalyParams().horizon_frames
    for n, (a, active) in enumerate(with_guard):
        if n < h:                                          # no 1 s old prediction to compare with yet
            assert a.risk == 0.0 and active == ()
    a, active = with_guard[-1]
    assert active == (7,) and st.guard.score > AnomalyParams().threshold
    assert a.risk > 0 and a.first_conflict_id == 7 and np.isfinite(a.first_conflict_time)


def test_the_flag_is_held_then_released_and_a_frame_gap_gives_no_residual():
    g = AnomalyGuard(AnomalyParams(hold_s=0.5))
    h = GraphHistory()
    for n in range(30):
        t = n * DT
        h.push(t, _ego(), _car(7, 12.0, 40.0 - 10.0 * t, -10.0)[None])
        graph = h.graph()
        misbehaving = n < 12          # predicted to stop for 1.2 s, then predicted right
        pred = _prediction(t, graph, stops=misbehaving)
        out = g.step(graph, pred)
        if n == 12:     # flagged: its constant-velocity boxes, inflated, beside the predictor's
            assert g.active(t) == (7,) and out.ids.tolist() == [7, 7]
            np.testing.assert_allclose(out.sizes[1], [5.5, 2.5])
            np.testing.assert_allclose(out.traj[1, 9, :2], [12.0, 40.0 - 10.0 * t - 10.0])
        elif not g.active(t):
            assert out is pred
    assert g.active(t) == ()           # the last wrong prediction (frame 11) fell due at 2.1 s: 0.8 s ago > hold_s
    g.reset()
    h = GraphHistory()
    for n in list(range(10)) + [12]:   # frame 10 and 11 missing: nothing falls due at frame 12
        t = n * DT
        h.push(t, _ego(), _car(7, 12.0, 40.0 - 10.0 * t, -10.0)[None])
        g.step(h.graph(), _prediction(t, h.graph(), stops=True))
    assert g.scores == {} and g.active(t) == ()


def test_inputs_and_settings_are_checked():
    with pytest.raises(ValueError, match="graph"):
        AnomalyGuard().step(None, Prediction(t=0.0, ids=np.zeros(0, np.int64), traj=np.zeros((0, T_F, 3)),
                                             sizes=np.zeros((0, 2))))
    for bad in (dict(horizon_frames=0), dict(threshold=0.0), dict(sigma0_m=float("nan")), dict(hold_s=-1.0)):
        with pytest.raises(ValueError, match=next(iter(bad))):
            AnomalyParams(**bad)
    assert RiskStage(anomaly=AnomalyParams()).needs_graph and not RiskStage().needs_graph
