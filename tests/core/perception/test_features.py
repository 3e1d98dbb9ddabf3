"""Eq. 1 features, the graph history and the ego-frame transform, against hand-computed values."""
import numpy as np
import pytest

from stgat_hrl_ros.core.perception.features import (
    FEAT,
    FEATURE_FIELDS,
    GraphHistory,
    ego_features,
    object_features,
    to_ego_frame,
)
from stgat_hrl_ros.core.types import EGO, EGO_FIELDS, OBJ, OBJ_FIELDS


def obj_row(id_, x, y, yaw=0.0, vx=0.0, vy=0.0, ax=0.0, ay=0.0, r=0.0, L=5.0, W=2.0, sig=0.0):
    row = np.zeros(len(OBJ_FIELDS))
    for k, v in dict(id=id_, x=x, y=y, yaw=yaw, vx=vx, vy=vy, ax=ax, ay=ay, yaw_rate=r,
                     length=L, width=W, turn_signal=sig).items():
        row[OBJ[k]] = v
    return row


def ego_vec(x=0.0, y=0.0, yaw=0.0, v=0.0, r=0.0, sig=0.0):
    e = np.zeros(len(EGO_FIELDS))
    e[EGO["x"]], e[EGO["y"]], e[EGO["yaw"]] = x, y, yaw
    e[EGO["vx"]], e[EGO["vy"]] = v * np.cos(yaw), v * np.sin(yaw)
    e[EGO["yaw_rate"]], e[EGO["speed"]] = r, v
    e[EGO["length"]], e[EGO["width"]], e[EGO["turn_signal"]] = 5.0, 2.0, sig
    return e


def test_fields():
    assert FEATURE_FIELDS == ("x", "y", "yaw", "vx", "vy", "ax", "ay", "wx", "wy", "p")


def test_object_features_hand_computed_north_heading():
    # heading north (pi/2) at 10 m/s, yaw rate 0.2 rad/s, braking 1 m/s^2, left signal
    row = obj_row(3, 12.0, -4.0, yaw=np.pi / 2, vx=0.0, vy=10.0, ax=0.0, ay=-1.0, r=0.2, sig=1)
    f = object_features(row[None])
    assert f.shape == (1, 10)
    # omega * (-sin phi, cos phi) = 0.2 * (-1, 0)
    np.testing.assert_allclose(f[0], [12.0, -4.0, np.pi / 2, 0.0, 10.0, 0.0, -1.0, -0.2, 0.0, 1.0], atol=1e-12)


def test_object_features_heading_unit_vector_derivative():
    yaw, r = 2.5, -0.3
    f = object_features(obj_row(0, 0, 0, yaw=yaw, r=r, sig=-1)[None])[0]
    eps = 1e-6  # finite difference of (cos, sin) of yaw(t) = yaw + r t
    num = (np.array([np.cos(yaw + r * eps), np.sin(yaw + r * eps)]) - [np.cos(yaw), np.sin(yaw)]) / eps
    np.testing.assert_allclose(f[[FEAT["wx"], FEAT["wy"]]], num, atol=1e-5)
    assert f[FEAT["p"]] == -1.0


def test_ego_features():
    f = ego_features(ego_vec(1.0, 2.0, yaw=np.pi, v=5.0, r=0.5, sig=-1))
    np.testing.assert_allclose(f, [1, 2, np.pi, -5, 0, 0, 0, 0, -0.5, -1], atol=1e-12)


@pytest.mark.parametrize("bad", [np.zeros((2, 5)), np.zeros(12)])
def test_bad_shapes(bad):
    with pytest.raises(ValueError, match="shape"):
        object_features(bad)


def test_nan_refused():
    row = obj_row(0, np.nan, 0)
    with pytest.raises(ValueError, match="NaN"):
        object_features(row[None])
    with pytest.raises(ValueError, match="shape"):
        ego_features(np.zeros(3))


def test_history_masks_order_and_drop():
    h = GraphHistory(T_h=3)
    # frame 0: ids 7, 2; frame 1: id 2 only; frame 2: ids 5, 2
    h.push(0.0, ego_vec(0.0), np.stack([obj_row(7, 10, 0), obj_row(2, 20, 0)]))
    g = h.graph()
    assert g.ids.tolist() == [-1, 2, 7]
    assert g.feats.shape == (3, 3, 10) and g.mask.shape == (3, 3)
    assert g.mask.tolist() == [[False] * 3, [False] * 3, [True, True, True]]
    h.push(0.1, ego_vec(1.0), obj_row(2, 21, 0)[None])
    h.push(0.2, ego_vec(2.0), np.stack([obj_row(5, 30, 1), obj_row(2, 22, 0)]))
    ids, feats, mask, sizes = h.graph()
    assert ids.tolist() == [-1, 2, 5, 7]
    assert ids.dtype == np.int64
    np.testing.assert_array_equal(mask, [[1, 1, 0, 1], [1, 1, 0, 0], [1, 1, 1, 0]])
    np.testing.assert_allclose(feats[:, 1, 0], [20, 21, 22])          # id 2 x over time
    np.testing.assert_allclose(feats[:, 0, 0], [0, 1, 2])             # ego row 0
    assert np.all(feats[~mask] == 0)                                  # absent frames zero-filled
    np.testing.assert_allclose(sizes, [[5, 2]] * 4)
    # id 7 was last seen at frame 0: after 3 more frames without it, it is dropped
    h.push(0.3, ego_vec(3.0), obj_row(2, 23, 0)[None])
    assert h.graph().ids.tolist() == [-1, 2, 5]
    h.push(0.4, ego_vec(4.0), np.zeros((0, len(OBJ_FIELDS))))
    h.push(0.5, ego_vec(5.0), np.zeros((0, len(OBJ_FIELDS))))
    assert h.graph().ids.tolist() == [-1, 2]   # id 2 last seen at 0.3, still inside the window
    h.push(0.6, ego_vec(6.0), np.zeros((0, len(OBJ_FIELDS))))
    assert h.graph().ids.tolist() == [-1]
    assert h.graph().t == pytest.approx(0.6)


def test_history_time_rules_and_max_agents():
    h = GraphHistory(T_h=2, max_agents=3)
    objs = np.stack([obj_row(i, 10.0 * (5 - i), 0) for i in range(5)])  # id 4 nearest
    h.push(1.0, ego_vec(), objs)
    h.push(1.0, ego_vec(), objs)               # same t replaces, not appends
    assert h.graph().mask.tolist() == [[False] * 3, [True] * 3]
    assert h.graph().ids.tolist() == [-1, 3, 4]   # the two nearest objects
    with pytest.raises(ValueError, match="older"):
        h.push(0.5, ego_vec(), objs)
    with pytest.raises(ValueError, match="duplicate"):
        h.push(2.0, ego_vec(), np.stack([obj_row(1, 0, 0), obj_row(1, 1, 0)]))
    with pytest.raises(ValueError, match="empty"):
        GraphHistory().graph()


def test_to_ego_frame_values():
    f = object_features(obj_row(0, 10.0, 5.0, yaw=np.pi / 2, vx=0.0, vy=10.0, ax=1.0, r=0.2)[None])
    g = to_ego_frame(f, (10.0, 0.0, np.pi / 2))[0]
    # 5 m ahead of an ego heading north, same heading: x=5, y=0, yaw 0, v along +x
    np.testing.assert_allclose(g, [5, 0, 0, 10, 0, 0, -1, 0, 0.2, 0], atol=1e-12)


def test_to_ego_frame_invariance_under_rigid_motion():
    rng = np.random.default_rng(0)
    rows = np.stack([obj_row(i, *rng.uniform(-50, 50, 2), yaw=rng.uniform(-3, 3), vx=rng.normal(),
                             vy=rng.normal(), ax=rng.normal(), ay=rng.normal(), r=rng.normal(), sig=1)
                     for i in range(6)])
    ego = np.array([3.0, -7.0, 0.4])
    f = object_features(rows)
    ref = to_ego_frame(f, ego)
    # move the whole scene by a rotation th and translation tr: features in the ego frame are unchanged
    th, tr = 1.3, np.array([100.0, -40.0])
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    moved = rows.copy()
    for a, b in (("x", "y"), ("vx", "vy"), ("ax", "ay")):
        moved[:, [OBJ[a], OBJ[b]]] = rows[:, [OBJ[a], OBJ[b]]] @ R.T
    moved[:, [OBJ["x"], OBJ["y"]]] += tr
    moved[:, OBJ["yaw"]] += th
    ego_m = np.concatenate([R @ ego[:2] + tr, [ego[2] + th]])
    np.testing.assert_allclose(to_ego_frame(object_features(moved), ego_m), ref, atol=1e-9)
    # (wx, wy) in the ego frame equals omega * (-sin, cos) of the relative yaw
    np.testing.assert_allclose(ref[:, FEAT["wx"]], -rows[:, OBJ["yaw_rate"]] * np.sin(ref[:, FEAT["yaw"]]), atol=1e-12)


def test_to_ego_frame_mask_keeps_zeros_and_dtype():
    f = np.zeros((2, 3, 10), dtype=np.float32)
    m = np.array([[True, False, True], [False, False, True]])
    out = to_ego_frame(f, (5.0, 5.0, 0.0), mask=m)
    assert out.dtype == np.float32
    assert np.all(out[~m] == 0) and np.all(out[m][:, 0] == -5.0)
    with pytest.raises(ValueError, match="mask"):
        to_ego_frame(f, (0, 0, 0), mask=np.ones(3, bool))


def test_to_ego_frame_batched_poses():
    rng = np.random.default_rng(3)
    feats = rng.normal(size=(4, 3, 5, 10))
    poses = rng.normal(size=(4, 3))
    batched = to_ego_frame(feats, poses[:, None, None, :])
    for b in range(4):
        np.testing.assert_allclose(batched[b], to_ego_frame(feats[b], poses[b]), atol=1e-12)
    with pytest.raises(ValueError, match="broadcast"):
        to_ego_frame(feats, np.zeros((3, 3)))
