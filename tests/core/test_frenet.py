"""Frenet frame on hand-made lines: straight, circular arc, projections both ways."""
import numpy as np
import pytest

from stgat_hrl_ros.core.frenet import FrenetFrame
from stgat_hrl_ros.core.geometry import wrap_angle


def arc(radius=20.0, n=200, span=np.pi):
    th = np.linspace(0.0, span, n)
    return np.stack([radius * np.cos(th), radius * np.sin(th)], axis=1)


def test_straight_line_projection_is_exact():
    f = FrenetFrame(np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]]))
    s, d = f.to_frenet(np.array([[5.0, 2.0], [15.0, -1.5]]))
    np.testing.assert_allclose(s, [5.0, 15.0])
    np.testing.assert_allclose(d, [2.0, -1.5])  # left of travel is positive (REP-103)
    assert f.length == pytest.approx(20.0)


def test_arc_left_turn_curvature_and_roundtrip():
    f = FrenetFrame(arc())
    assert f.length == pytest.approx(np.pi * 20.0, rel=1e-3)
    # a CCW arc turns left: positive curvature 1/R; the centre lies to the left (d > 0)
    assert float(f.curvature_at(30.0)) == pytest.approx(1 / 20.0, rel=1e-3)
    s, d = f.to_frenet(np.array([0.0, 18.0]))  # 2 m inside the ring at the top
    assert float(s) == pytest.approx(np.pi * 10.0, rel=1e-3)
    assert float(d) == pytest.approx(2.0, abs=1e-2)
    xy = f.to_cartesian(s, d)
    np.testing.assert_allclose(xy, [0.0, 18.0], atol=1e-2)


def test_s_hint_picks_the_nearby_branch():
    # a hairpin: the two legs are 4 m apart; without a hint the nearest leg wins
    pts = np.vstack([np.stack([np.linspace(0, 50, 51), np.zeros(51)], 1),
                     np.stack([np.linspace(50, 0, 51), np.full(51, 4.0)], 1)])
    f = FrenetFrame(pts)
    s_far, _ = f.to_frenet(np.array([10.0, 2.5]))
    s_near, d_near = f.to_frenet(np.array([10.0, 2.5]), s_hint=10.0)
    assert float(s_near) == pytest.approx(10.0, abs=1e-6) and float(d_near) == pytest.approx(2.5)
    assert float(s_far) > 50.0


def test_heading_error_and_wrap():
    f = FrenetFrame(np.array([[0.0, 0.0], [0.0, 10.0]]))   # heading +pi/2
    s, d = f.to_frenet(np.array([1.0, 3.0]))
    assert (float(s), float(d)) == pytest.approx((3.0, -1.0))
    assert float(wrap_angle(np.pi / 2 + 0.1 - f.heading_at(float(s)))) == pytest.approx(0.1)
    assert float(wrap_angle(3 * np.pi)) == pytest.approx(-np.pi)


@pytest.mark.parametrize("bad", [np.zeros((1, 2)), np.zeros((3, 3)), np.array([[0, 0], [np.nan, 1.0]])])
def test_bad_centerline_refused(bad):
    with pytest.raises(ValueError):
        FrenetFrame(bad)


def test_the_route_follower_keeps_to_the_branch_it_is_on_and_projects_a_position_once():
    """RouteFollower: on a ring route (it ends where it began) an ego that has driven the lap and
    goes on past the start still projects onto the end of the route (the last position is the
    hint), where a projection without one lands on its start; the same position asked twice is
    not projected again (the StallBreaker and the YieldGate share one follower per step)."""
    from unittest import mock

    from stgat_hrl_ros.core.frenet import RouteFollower

    th = np.linspace(0.0, 2 * np.pi, 400)
    follower = RouteFollower(np.stack([20 * np.cos(th), 20 * np.sin(th)], 1))
    lap = follower.frame.length
    for f in np.linspace(0.0, 0.99, 100):                              # drive the lap
        follower.s(follower.frame.point_at(f * lap))
    past = np.array([20 * np.cos(0.01), 20 * np.sin(0.01)])            # 0.2 m past the start
    assert follower.s(past) > 0.99 * lap
    assert follower.frame.to_frenet(past)[0] < 0.01 * lap              # what no hint gives
    with mock.patch.object(follower.frame, "to_frenet", wraps=follower.frame.to_frenet) as proj:
        assert follower.s(past) == follower.s(past.copy()) and proj.call_count == 0
        xy = follower.frame.point_at(0.5)
        follower.s(xy), follower.s(xy.copy())
        assert proj.call_count == 1
    # the lateral offset comes with it (left +), also for a position asked again
    outside = np.array([21.0 * np.cos(-0.3), 21.0 * np.sin(-0.3)])    # 1 m outside a CCW ring: right
    s_out, d_out = follower.sd(outside)
    assert d_out == pytest.approx(-1.0, abs=0.01) and follower.sd(outside.copy()) == (s_out, d_out)
    assert follower.sd(0.95 * outside)[1] == pytest.approx(0.05, abs=0.01)              # 19.95 m: inside, left
