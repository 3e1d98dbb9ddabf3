"""Frenet trajectory generator: boundary conditions, bounds, continuity, Cartesian mapping."""
import numpy as np
import pytest

from stgat_hrl_ros.core.frenet import FrenetFrame
from stgat_hrl_ros.core.planning.trajectory import (
    PlannedTrajectory,
    TrajectoryParams,
    generate_trajectory,
    quintic_coefficients,
    speed_profile_duration,
)

STRAIGHT = FrenetFrame(np.column_stack([np.arange(0.0, 300.0, 1.0), np.zeros(300)]))
R = 30.0
_th = np.linspace(-np.pi / 2, np.pi, 300)
ARC = FrenetFrame(np.column_stack([R * np.cos(_th), R * np.sin(_th) + R]))  # CCW circle, starts at origin heading +x


def test_quintic_boundary_conditions():
    c = quintic_coefficients(0.5, -0.4, 0.3, 3.5, 2.5)
    p = np.polynomial.Polynomial(c)
    assert p(0) == pytest.approx(0.5) and p.deriv()(0) == pytest.approx(-0.4) and p.deriv(2)(0) == pytest.approx(0.3)
    assert p(2.5) == pytest.approx(3.5) and p.deriv()(2.5) == pytest.approx(0, abs=1e-12)
    assert p.deriv(2)(2.5) == pytest.approx(0, abs=1e-12)


def test_lane_change_hits_d_end_and_v_target():
    tr = generate_trajectory(STRAIGHT, t0=5.0, s0=10.0, d0=0.0, v0=8.0, d_end=3.5, v_target=10.0)
    assert isinstance(tr, PlannedTrajectory)
    assert tr.times.shape == (31,) and tr.times[0] == 0 and tr.times[-1] == pytest.approx(3.0)
    assert tr.t0 == 5.0
    assert tr.d[-1] == pytest.approx(3.5) and tr.d[0] == pytest.approx(0.0)
    assert tr.v[0] == pytest.approx(8.0) and tr.v[-1] == pytest.approx(10.0)
    # on a straight x-axis reference, the Cartesian path is (s, d) itself
    np.testing.assert_allclose(tr.xy, np.column_stack([tr.s, tr.d]), atol=1e-9)
    # symmetric minimum-jerk lane change: half way at half time
    assert tr.d[15] == pytest.approx(1.75, abs=1e-9)
    # yaw = atan(d_dot / v): left lane change turns left first, straight at the end
    assert tr.yaw[0] == pytest.approx(0.0, abs=1e-12) and tr.yaw[10] > 0.05 and tr.yaw[-1] == pytest.approx(0, abs=1e-9)


def test_d_continuous_and_matches_initial_rate():
    tr = generate_trajectory(STRAIGHT, 0.0, 0.0, d0=1.0, v0=10.0, d_end=-2.0, v_target=10.0, d_dot0=0.5)
    dd = np.diff(tr.d) / 0.1
    # no jumps: the lateral rate changes by at most max|d_ddot| * dt (~2.6 m/s^2 here) per sample
    assert np.max(np.abs(np.diff(dd))) < 0.3
    assert abs(dd[-1]) < 0.05                              # arrives with zero lateral rate
    assert (tr.d[1] - tr.d[0]) / 0.1 == pytest.approx(0.5, abs=0.05)
    assert tr.d[-1] == pytest.approx(-2.0)
    # s advances at v: constant 10 m/s
    np.testing.assert_allclose(tr.s, 10.0 * tr.times, atol=1e-9)


def test_speed_bounds_and_never_negative():
    p = TrajectoryParams(a_max=2.0, b_max=3.0, j_max=3.0)
    up = generate_trajectory(STRAIGHT, 0, 0, 0, v0=0.0, d_end=0, v_target=20.0, horizon=6.0, params=p)
    acc = np.diff(up.v) / 0.1
    assert acc.max() <= 2.0 + 1e-6 and up.v[-1] < 20.0     # unreachable in 6 s under the bounds: ends short
    assert np.all(np.diff(up.v) >= -1e-12)
    down = generate_trajectory(STRAIGHT, 0, 0, 0, v0=3.0, d_end=0, v_target=0.0, a0=-3.0, horizon=5.0, params=p)
    assert np.all(down.v >= 0) and down.v[-1] == 0.0
    assert np.all(np.diff(down.s) >= -1e-12)               # never reverses
    assert (np.diff(down.v) / 0.1).min() >= -3.0 - 0.05
    # a reachable target is reached and held
    ok = generate_trajectory(STRAIGHT, 0, 0, 0, v0=10.0, d_end=0, v_target=8.0, horizon=3.0, params=p)
    assert ok.v[-1] == pytest.approx(8.0) and ok.a[-1] == pytest.approx(0.0)


def test_speed_profile_duration_respects_jerk():
    p = TrajectoryParams(a_max=10.0, b_max=10.0, j_max=1.0)
    Tv = speed_profile_duration(0.0, 0.0, 3.0, p, 0.1)
    # cubic 0 -> 3 m/s: jerk at t=0 is 6*dv/T^2 <= 1 -> T >= sqrt(18) = 4.24
    assert Tv == pytest.approx(4.3, abs=1e-9)


def test_standstill_does_not_slide_sideways():
    tr = generate_trajectory(STRAIGHT, 0, 50.0, d0=0.0, v0=0.0, d_end=3.5, v_target=0.0)
    np.testing.assert_allclose(tr.d, 0.0, atol=1e-12)
    np.testing.assert_allclose(tr.xy, [[50.0, 0.0]] * 31, atol=1e-12)
    assert np.all(tr.yaw == 0.0)


def test_arc_follows_the_curve():
    tr = generate_trajectory(ARC, 0, s0=0.0, d0=0.0, v0=10.0, d_end=0.0, v_target=10.0)
    r = np.hypot(tr.xy[:, 0], tr.xy[:, 1] - R)
    np.testing.assert_allclose(r, R, atol=0.05)            # on the circle
    np.testing.assert_allclose(tr.yaw, np.mod(tr.s / R + np.pi, 2 * np.pi) - np.pi, atol=0.02)
    out = generate_trajectory(ARC, 0, s0=0.0, d0=0.0, v0=10.0, d_end=-2.0, v_target=10.0)  # d < 0: outward (right)
    assert np.hypot(out.xy[-1, 0], out.xy[-1, 1] - R) == pytest.approx(R + 2.0, abs=0.05)


@pytest.mark.parametrize("kw,msg", [(dict(v0=-1.0), "v0"), (dict(d_end=np.nan), "d_end"),
                                     (dict(dt=0.0), "dt"), (dict(T_lat=0.0), "T_lat")])
def test_bad_inputs(kw, msg):
    args = dict(t0=0.0, s0=0.0, d0=0.0, v0=5.0, d_end=0.0, v_target=5.0)
    args.update(kw)
    with pytest.raises(ValueError, match=msg):
        generate_trajectory(STRAIGHT, **args)
    with pytest.raises(ValueError, match="j_max"):
        TrajectoryParams(j_max=0)


def test_planned_trajectory_shape_check():
    with pytest.raises(ValueError, match="xy"):
        PlannedTrajectory(0.0, np.arange(3.0), np.zeros((2, 2)), np.zeros(3), np.zeros(3))
    p = PlannedTrajectory(0.0, np.arange(3.0), np.zeros((3, 2)), np.zeros(3), np.ones(3))
    assert p.s is None and p.poses().shape == (3, 3)
