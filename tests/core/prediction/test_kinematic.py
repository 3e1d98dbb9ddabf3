"""CV / CTRV baselines on hand-made motions."""
import numpy as np
import pytest

from stgat_hrl_ros.core.prediction.kinematic import PredictorInputError, estimate_yaw_rate, predict_ctrv, predict_cv

DT = 0.1


def _state(x, y, yaw, v, w=0.0, p=0.0):
    vx, vy = v * np.cos(yaw), v * np.sin(yaw)
    return [x, y, yaw, vx, vy, 0.0, 0.0, -w * np.sin(yaw), w * np.cos(yaw), p]


def _line(T=10, x0=3.0, y0=-2.0, yaw=0.7, v=8.0):
    f = np.zeros((T, 1, 10))
    for k in range(T):
        s = v * (k - T + 1) * DT
        f[k, 0] = _state(x0 + s * np.cos(yaw), y0 + s * np.sin(yaw), yaw, v)
    return f, np.ones((T, 1), bool)


def _circle(T=10, R=20.0, v=6.0, cx=5.0, cy=1.0, ccw=True):
    w = v / R * (1 if ccw else -1)
    f = np.zeros((T, 1, 10))
    for k in range(T):
        tt = (k - T + 1) * DT
        ang = w * tt
        th = ang + (np.pi / 2 if ccw else -np.pi / 2)
        f[k, 0] = _state(cx + R * np.cos(ang), cy + R * np.sin(ang), th, v, w)
    return f, np.ones((T, 1), bool), w, R, (cx, cy)


def test_cv_straight_line_exact():
    f, m = _line()
    out = predict_cv(f, m, T_f=30, dt=DT)
    assert out.shape == (1, 30, 3)
    tau = np.arange(1, 31) * DT
    np.testing.assert_allclose(out[0, :, 0], 3.0 + 8.0 * np.cos(0.7) * tau, atol=1e-9)
    np.testing.assert_allclose(out[0, :, 1], -2.0 + 8.0 * np.sin(0.7) * tau, atol=1e-9)
    np.testing.assert_allclose(out[0, :, 2], 0.7)


def test_ctrv_equals_cv_on_straight_line():
    f, m = _line()
    np.testing.assert_allclose(predict_ctrv(f, m), predict_cv(f, m), atol=1e-9)


def test_ctrv_follows_circle_exactly():
    f, m, w, R, (cx, cy) = _circle()
    out = predict_ctrv(f, m, T_f=30, dt=DT)
    tau = np.arange(1, 31) * DT
    np.testing.assert_allclose(out[0, :, 0], cx + R * np.cos(w * tau), atol=1e-6)
    np.testing.assert_allclose(out[0, :, 1], cy + R * np.sin(w * tau), atol=1e-6)
    np.testing.assert_allclose(out[0, :, 2], np.pi / 2 + w * tau, atol=1e-9)
    cv = predict_cv(f, m, T_f=30, dt=DT)
    # the CV error grows ~ v^2 t^2 / (2R) on a curve
    assert np.hypot(*(cv[0, -1, :2] - out[0, -1, :2])) > 4.0


def test_clockwise_circle():
    f, m, w, R, (cx, cy) = _circle(ccw=False)
    out = predict_ctrv(f, m, T_f=20, dt=DT)
    tau = np.arange(1, 21) * DT
    np.testing.assert_allclose(out[0, :, 0], cx + R * np.cos(w * tau), atol=1e-6)
    np.testing.assert_allclose(out[0, :, 1], cy + R * np.sin(w * tau), atol=1e-6)


def test_uses_latest_valid_frame_and_extrapolates_over_gap():
    f, m = _line(T=10)
    m[-2:, 0] = False       # not seen for the last two frames
    f[-2:, 0] = 999.0       # garbage where masked must not be read
    out = predict_cv(f, m, T_f=5, dt=DT)
    full, _ = _line(T=10)
    ref = predict_cv(full, np.ones((10, 1), bool), T_f=5, dt=DT)
    np.testing.assert_allclose(out, ref, atol=1e-9)
    np.testing.assert_allclose(predict_ctrv(f, m, T_f=5), predict_ctrv(full, np.ones((10, 1), bool), T_f=5),
                               atol=1e-9)


def test_vectorised_over_agents_and_never_seen_is_nan():
    a, _ = _line()
    b, _, _, _, _ = _circle()
    f = np.concatenate([a, b, np.zeros_like(a)], axis=1)
    m = np.ones((10, 3), bool)
    m[:, 2] = False
    for fn in (predict_cv, predict_ctrv):
        out = fn(f, m)
        assert out.shape == (3, 30, 3)
        np.testing.assert_allclose(out[0], fn(a, np.ones((10, 1), bool))[0])
        np.testing.assert_allclose(out[1], fn(b, np.ones((10, 1), bool))[0])
        assert np.isnan(out[2]).all()


def test_yaw_rate_median_is_robust_to_one_outlier():
    f, m, w, _, _ = _circle()
    yaw = f[-1, 0, 2]
    f[-1, 0, 7], f[-1, 0, 8] = -5.0 * np.sin(yaw), 5.0 * np.cos(yaw)   # a 5 rad/s glitch
    np.testing.assert_allclose(estimate_yaw_rate(f, m), [w], atol=1e-9)


def test_slow_vehicle_does_not_spin():
    f, m, _, _, _ = _circle(v=0.2)
    out = predict_ctrv(f, m, T_f=30)
    np.testing.assert_allclose(out[0, :, 2], f[-1, 0, 2])


@pytest.mark.parametrize("fn", [predict_cv, predict_ctrv])
def test_bad_inputs_raise_clear_errors(fn):
    f, m = _line()
    with pytest.raises(PredictorInputError, match=r"\(T_h, N, 10\)"):
        fn(f[..., :9], m)
    with pytest.raises(PredictorInputError, match="mask"):
        fn(f, m[:, :0])
    with pytest.raises(PredictorInputError, match="T_f"):
        fn(f, m, T_f=0)
    with pytest.raises(PredictorInputError, match="dt"):
        fn(f, m, dt=0.0)
    with pytest.raises(PredictorInputError, match="boolean"):
        fn(f, m * 2.0)
