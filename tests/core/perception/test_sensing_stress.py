"""Sensing stresses (core/perception/stress.py) on the rig's detections: noise has the requested sigma,
misses drop the requested share, latency delays by k frames, an occluded vehicle is not detected;
deterministic per seed; no stress / level 0 is SensorRig.filter exactly; every driver takes them."""
import numpy as np
import pytest

from stgat_hrl_ros.core.perception.sensor import SensorRig
from stgat_hrl_ros.core.perception.stage import PerceptionStage
from stgat_hrl_ros.core.perception.stress import Detector, SensingStress, occluded_points
from stgat_hrl_ros.core.types import EGO, EGO_FIELDS, OBJ, OBJ_FIELDS, Observation


def _ego(x=0.0, y=0.0, yaw=0.0):
    e = np.zeros(len(EGO_FIELDS))
    e[EGO["x"]], e[EGO["y"]], e[EGO["yaw"]] = x, y, yaw
    e[EGO["length"]], e[EGO["width"]] = 5.0, 2.0
    return e


def _objs(rows):
    """rows of (id, x, y, yaw, speed) -> OBJ_FIELDS rows of 5 x 2 m cars."""
    out = np.zeros((len(rows), len(OBJ_FIELDS)))
    for i, (vid, x, y, yaw, v) in enumerate(rows):
        out[i, [OBJ["id"], OBJ["x"], OBJ["y"], OBJ["yaw"]]] = vid, x, y, yaw
        out[i, OBJ["vx"]], out[i, OBJ["vy"]] = v * np.cos(yaw), v * np.sin(yaw)
        out[i, OBJ["length"]], out[i, OBJ["width"]] = 5.0, 2.0
    return out


ROW = _objs([(1, 15.0, 2.0, 0.3, 8.0), (2, 25.0, -4.0, -0.2, 6.0), (3, 30.0, 8.0, 1.0, 9.0)])


def test_no_stress_and_level_zero_are_the_rig_filter():
    rig = SensorRig("front")
    objs = _objs([(1, 15.0, 2.0, 0.0, 5.0), (2, -10.0, 0.0, 0.0, 5.0), (3, 20.0, 30.0, 0.0, 5.0)])
    for st in (None, SensingStress(), SensingStress(noise=0.0, misses=0.0, latency=0, occlusion=False)):
        d = Detector(rig, st)
        assert d.stress is None
        assert np.array_equal(d.detect(_ego(), objs), rig.filter(_ego(), objs))


def test_noise_has_the_requested_sigma():
    sigma = 0.7
    d = Detector(SensorRig("surround"), SensingStress(noise=sigma))
    d.reset(3)
    outs = np.concatenate([d.detect(_ego(), ROW) for _ in range(4000)])
    ref = np.tile(ROW, (4000, 1))
    err = outs - ref
    assert np.std(err[:, OBJ["x"]]) == pytest.approx(sigma, rel=0.03)
    assert np.std(err[:, OBJ["y"]]) == pytest.approx(sigma, rel=0.03)
    assert abs(np.mean(err[:, OBJ["x"]])) < 0.03
    dyaw = (err[:, OBJ["yaw"]] + np.pi) % (2 * np.pi) - np.pi
    assert np.std(dyaw) == pytest.approx(np.sqrt(2) * sigma / 5.0, rel=0.03)     # the documented scaling
    dv = np.hypot(outs[:, OBJ["vx"]], outs[:, OBJ["vy"]]) - np.hypot(ref[:, OBJ["vx"]], ref[:, OBJ["vy"]])
    assert np.std(dv) == pytest.approx(np.sqrt(2) * sigma / 1.0, rel=0.03)     # speeds 6-9 m/s: no clamping
    heading = np.arctan2(outs[:, OBJ["vy"]], outs[:, OBJ["vx"]]) - outs[:, OBJ["yaw"]]
    assert np.allclose((heading + np.pi) % (2 * np.pi) - np.pi, 0.0, atol=1e-9)  # velocity turned with the yaw
    for k in ("id", "length", "width", "ax", "ay", "yaw_rate", "turn_signal"):
        assert np.all(err[:, OBJ[k]] == 0.0)                     # only pose and speed are perturbed


def test_misses_drop_the_requested_share():
    objs = _objs([(i, 10.0 + 2 * i, 0.0, 0.0, 5.0) for i in range(20)])
    for p in (0.1, 0.3):
        d = Detector(SensorRig("surround"), SensingStress(misses=p))
        d.reset(1)
        kept = np.mean([len(d.detect(_ego(), objs)) / len(objs) for _ in range(1500)])
        assert 1.0 - kept == pytest.approx(p, abs=0.01)
    d = Detector(SensorRig("surround"), SensingStress(misses=1.0))
    assert len(d.detect(_ego(), objs)) == 0


def test_latency_delays_by_k_frames():
    for k in (1, 2, 5):
        d = Detector(SensorRig("surround"), SensingStress(latency=k))
        d.reset(0)
        frames = [_objs([(1, 10.0 + t, 0.0, 0.0, 5.0), (2 + t % 3, -20.0, 5.0, 0.0, 3.0)]) for t in range(20)]
        for t, objs in enumerate(frames):
            out = d.detect(_ego(), objs)
            if t < k:
                assert out.shape == (0, len(OBJ_FIELDS))          # nothing has come through yet
            else:
                assert np.array_equal(out, frames[t - k])
        d.reset(0)                                               # a new episode starts empty
        assert len(d.detect(_ego(), frames[0])) == 0


def test_delayed_detections_carry_their_capture_time():
    d = Detector(SensorRig("surround"), SensingStress(latency=2))
    d.reset(0)
    stamps = []
    for i in range(5):
        d.detect(_ego(), ROW, 0.1 * i)
        stamps.append(d.stamp)
    assert stamps[2:] == [0.0, 0.1, 0.2]                       # two frames old
    plain = Detector(SensorRig("surround"))
    plain.detect(_ego(), ROW, 0.7)
    assert plain.stamp == 0.7


def test_perception_advances_delayed_detections_to_the_frame_time():
    """Latency compensation: a car at constant speed, detected 3 frames late, is placed where it
    is now (its delayed position plus 0.3 s of its motion), not where it was."""
    def car(t):
        return _objs([(1, 12.0 + 8.0 * t, 1.0, 0.0, 8.0)])

    st = PerceptionStage(sensor="surround", memory_s=0.0, sensing=SensingStress(latency=3))
    st.reset(0)
    for i in range(8):
        t = 0.1 * i
        g = st.step(Observation(t=t, ego=_ego(), objects=car(t)))
    ids, feats, mask, _ = g
    from stgat_hrl_ros.core.perception.features import FEAT
    car_row = list(ids).index(1)
    assert mask[-1, car_row] and feats[-1, car_row, FEAT["x"]] == pytest.approx(12.0 + 8.0 * 0.7)
    # the frame before it too (the history holds compensated positions), and the speed unchanged
    assert feats[-2, car_row, FEAT["x"]] == pytest.approx(12.0 + 8.0 * 0.6)
    assert feats[-1, car_row, FEAT["vx"]] == pytest.approx(8.0)
    # with the memory on, the same: compensated first, then kept
    from stgat_hrl_ros.core.perception.sensor import TrackMemory
    m = TrackMemory(2.0)
    assert m.update(0.7, car(0.4), stamp=0.4)[0, OBJ["x"]] == pytest.approx(12.0 + 8.0 * 0.7)
    assert np.array_equal(TrackMemory(0.0).update(0.7, car(0.7), stamp=0.7), car(0.7))   # fresh: untouched


def test_an_occluded_vehicle_is_not_detected():
    rig = SensorRig("front")
    st = SensingStress(occlusion=True)
    d = Detector(rig, st)
    # B straight behind A in the camera's view: hidden; C beside it: seen; D peeking out past A's side: seen
    objs = _objs([(1, 10.0, 0.0, 0.0, 5.0), (2, 20.0, 0.0, 0.0, 5.0), (3, 20.0, 8.0, 0.0, 5.0),
                  (4, 22.0, 2.6, 0.0, 5.0)])
    ids = set(d.detect(_ego(), objs)[:, OBJ["id"]].astype(int))
    assert ids == {1, 3, 4}
    assert set(rig.filter(_ego(), objs)[:, OBJ["id"]].astype(int)) == {1, 2, 3, 4}     # without the stress
    # the occluder is nearer than its target only: A is not hidden by B behind it
    assert 1 in set(d.detect(_ego(), objs[[1, 0]])[:, OBJ["id"]].astype(int))
    # from another viewpoint (ego moved left) B is in sight again
    assert 2 in set(d.detect(_ego(y=6.0), objs[:2])[:, OBJ["id"]].astype(int))
    # crossing traffic hides what is behind it, whatever its heading
    objs = _objs([(1, 12.0, 0.0, np.pi / 2, 5.0), (2, 30.0, 0.5, 0.3, 5.0)])
    assert set(d.detect(_ego(), objs)[:, OBJ["id"]].astype(int)) == {1}


def test_occlusion_rays():
    objs = _objs([(1, 10.0, 0.0, 0.0, 5.0), (2, 20.0, 0.0, 0.0, 5.0)])
    px, py, inside = SensorRig("surround").sample_points(_ego(), objs)
    hid = occluded_points(px, py, objs, np.zeros(2))
    assert hid[1].all()                                          # every point of B lies behind A
    assert not hid[0].any()                                      # A's own box does not hide A
    assert not occluded_points(px[:1], py[:1], objs[:1], np.zeros(2)).any()


def test_sensing_is_deterministic_per_seed():
    st = SensingStress(noise=0.5, misses=0.2)
    def run(seed):
        d = Detector(SensorRig("surround"), st)
        d.reset(seed)
        return [d.detect(_ego(), ROW) for _ in range(30)]
    a, b, c = run(100000), run(100000), run(100001)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not all(x.shape == y.shape and np.array_equal(x, y) for x, y in zip(a, c))


def test_levels_are_checked():
    for bad in ({"noise": -1.0}, {"misses": 1.5}, {"latency": 1.5}, {"latency": -1}, {"occlusion": 0.5}):
        with pytest.raises(ValueError):
            SensingStress.from_levels(bad)
    assert SensingStress.from_levels({"violators": 0.1}) is None
    assert SensingStress.from_levels({"latency": 3.0, "occlusion": 1}) == SensingStress(latency=3, occlusion=True)


def test_the_perception_stage_and_every_driver_see_the_stressed_detections():
    obs = Observation(t=0.0, ego=_ego(), objects=ROW, frame=0)
    stage = PerceptionStage(sensor="surround", memory_s=0.0, sensing=SensingStress(misses=1.0))
    stage.reset(5)
    g = stage.step(obs)
    assert int(np.sum(g.mask[-1])) == 1                          # the ego only
    plain = PerceptionStage(sensor="surround", memory_s=0.0)
    plain.reset(5)
    assert int(np.sum(plain.step(obs).mask[-1])) == 1 + len(ROW)
    from stgat_hrl_ros.drivers.registry import make_driver
    from stgat_hrl_ros.drivers.baselines import IDMDriver

    st = SensingStress(noise=0.3)
    for name in ("idm", "fsm-ttc", "classical", "gat-hrl"):
        drv = make_driver(name, scenario="roundabout", sensing=st)
        det = drv.detector if isinstance(drv, IDMDriver) else drv.perception.detector
        assert det.stress == st, name
