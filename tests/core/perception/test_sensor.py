"""Front-camera FOV filter: wedge edges, corner-in-FOV, range, surround, parameter validation."""
import numpy as np
import pytest

from stgat_hrl_ros.core.perception.sensor import SensorRig
from stgat_hrl_ros.core.types import EGO, EGO_FIELDS, OBJ, OBJ_FIELDS


def ego(x=0.0, y=0.0, yaw=0.0):
    e = np.zeros(len(EGO_FIELDS))
    e[EGO["x"]], e[EGO["y"]], e[EGO["yaw"]] = x, y, yaw
    e[EGO["length"]], e[EGO["width"]] = 5.0, 2.0
    return e


def obj(x, y, yaw=0.0, L=0.01, W=0.01, id_=0):
    r = np.zeros(len(OBJ_FIELDS))
    r[OBJ["id"]], r[OBJ["x"]], r[OBJ["y"]], r[OBJ["yaw"]] = id_, x, y, yaw
    r[OBJ["length"]], r[OBJ["width"]] = L, W
    return r


def bearing_point(deg, dist):
    return obj(dist * np.cos(np.deg2rad(deg)), dist * np.sin(np.deg2rad(deg)))


def test_wedge_edges_point_objects():
    rig = SensorRig("front", fov_deg=90.0, range_m=50.0)
    objs = np.stack([bearing_point(44.0, 20), bearing_point(46.0, 20), bearing_point(-44.0, 20),
                     bearing_point(-46.0, 20), bearing_point(180.0, 5)])
    assert rig.visible(ego(), objs).tolist() == [True, False, True, False, False]


def test_wedge_follows_ego_pose():
    rig = SensorRig("front", 90.0, 50.0)
    e = ego(100.0, 50.0, yaw=np.pi / 2)       # facing north
    objs = np.stack([obj(100.0, 70.0), obj(120.0, 50.0), obj(100.0, 30.0)])
    assert rig.visible(e, objs).tolist() == [True, False, False]


def test_corner_in_fov_makes_visible():
    rig = SensorRig("front", 90.0, 50.0)
    # centre at bearing 50.2 deg (outside the 45 deg half-FOV), but the front-right corner
    # (12.5, 10.0) is at 38.7 deg -> visible
    car = obj(10.0, 12.0, yaw=0.0, L=5.0, W=4.0)
    assert np.degrees(np.arctan2(12.0, 10.0)) > 45
    assert rig.visible(ego(), car[None]).tolist() == [True]
    tiny = obj(10.0, 12.0, L=0.1, W=0.1)       # same centre, no corner inside
    assert rig.visible(ego(), tiny[None]).tolist() == [False]


def test_range_and_surround():
    front = SensorRig("front", 90.0, range_m=30.0)
    surround = SensorRig("surround", range_m=30.0)
    objs = np.stack([obj(29.9, 0.0), obj(30.1, 0.0), obj(-10.0, 0.0), obj(0.0, -29.0), obj(-31.0, 0.0)])
    assert front.visible(ego(), objs).tolist() == [True, False, False, False, False]
    assert surround.visible(ego(), objs).tolist() == [True, False, True, True, False]
    # a long vehicle whose rear corners are in range although its centre is not
    truck = obj(33.0, 0.0, L=8.0, W=2.5)
    assert front.visible(ego(), truck[None]).tolist() == [True]


def test_mount_offset_and_filter():
    rig = SensorRig("front", 90.0, 50.0, mount_x_m=2.0)
    objs = np.stack([obj(3.0, 1.5, id_=1), obj(1.0, 0.5, id_=2)])   # 45 deg from the centre, 56 deg from the mount
    assert rig.visible(ego(), objs).tolist() == [False, False]
    assert SensorRig("front", 90.0, 50.0).visible(ego(), objs).tolist() == [True, True]
    assert rig.filter(ego(), np.zeros((0, len(OBJ_FIELDS)))).shape == (0, len(OBJ_FIELDS))
    assert SensorRig().filter(ego(), objs)[:, OBJ["id"]].tolist() == [1, 2]


@pytest.mark.parametrize("kw,msg", [(dict(fov_deg=0.0), "fov_deg"), (dict(fov_deg=361.0), "fov_deg"),
                                     (dict(range_m=0.0), "range_m"), (dict(kind="lidar"), "kind"),
                                     (dict(fov_deg=float("nan")), "fov_deg")])
def test_bad_params(kw, msg):
    with pytest.raises(ValueError, match=msg):
        SensorRig(**kw)


def test_fov_360_sees_behind():
    assert SensorRig("front", 360.0, 50.0).visible(ego(), obj(-10.0, 0.0)[None]).tolist() == [True]


def test_bad_inputs():
    with pytest.raises(ValueError, match="shape"):
        SensorRig().visible(ego(), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="NaN"):
        SensorRig().visible(ego(), obj(np.nan, 0)[None])


# ------------------------------------------------------------------ track memory (coasting)
def moving(id_, x, y, yaw, v, yaw_rate=0.0):
    r = obj(x, y, yaw=yaw, L=5.0, W=2.0, id_=id_)
    r[OBJ["vx"]], r[OBJ["vy"]] = v * np.cos(yaw), v * np.sin(yaw)
    r[OBJ["ax"]], r[OBJ["yaw_rate"]] = 1.0, yaw_rate
    return r


def test_track_memory_coasts_a_lost_track_and_forgets_it_after_memory_s():
    from stgat_hrl_ros.core.perception.sensor import TrackMemory

    mem = TrackMemory(2.0)
    a, b = moving(3, 10.0, 0.0, 0.0, 4.0), moving(5, 0.0, 10.0, np.pi / 2, 2.0)
    out = mem.update(0.0, np.stack([a, b]))
    assert out.shape == (2, len(OBJ_FIELDS))
    out = mem.update(0.5, b[None])                       # car 3 left the view 0.5 s ago
    assert sorted(out[:, OBJ["id"]]) == [3, 5]
    c = out[out[:, OBJ["id"]] == 3][0]
    assert c[OBJ["x"]] == pytest.approx(12.0) and c[OBJ["y"]] == pytest.approx(0.0)
    assert c[OBJ["ax"]] == 0.0 and c[OBJ["vx"]] == pytest.approx(4.0)
    assert sorted(mem.update(2.0, b[None])[:, OBJ["id"]]) == [3, 5]     # 2.0 s: still kept
    assert list(mem.update(2.1, b[None])[:, OBJ["id"]]) == [5]          # > memory_s: gone
    mem.reset()
    assert len(mem.update(3.0, np.zeros((0, len(OBJ_FIELDS))))) == 0


def test_coasting_follows_the_turn_rate():
    from stgat_hrl_ros.core.perception.sensor import coast_objects

    r = np.stack([moving(1, 0.0, 0.0, 0.0, 5.0, yaw_rate=0.5)] * 2)   # circle, radius 10 m about (0, 10)
    c = coast_objects(r, np.array([np.pi, 2 * np.pi]))     # a quarter and a half turn
    assert c[0, OBJ["x"]] == pytest.approx(10.0) and c[0, OBJ["y"]] == pytest.approx(10.0)
    assert c[0, OBJ["yaw"]] == pytest.approx(np.pi / 2)
    assert c[0, OBJ["vx"]] == pytest.approx(0.0, abs=1e-9) and c[0, OBJ["vy"]] == pytest.approx(5.0)
    assert c[1, OBJ["x"]] == pytest.approx(0.0, abs=1e-9) and c[1, OBJ["y"]] == pytest.approx(20.0)
    assert abs(c[1, OBJ["yaw"]]) == pytest.approx(np.pi)


def test_track_memory_off_and_bad_values():
    from stgat_hrl_ros.core.perception.sensor import TrackMemory

    mem = TrackMemory(0.0)
    a = moving(3, 10.0, 0.0, 0.0, 4.0)
    mem.update(0.0, a[None])
    assert len(mem.update(0.1, np.zeros((0, len(OBJ_FIELDS))))) == 0
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="memory_s"):
            TrackMemory(bad)
