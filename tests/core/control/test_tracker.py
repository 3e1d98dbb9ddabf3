"""Stanley/PI tracker and eq. 6 tracking errors on a closed-loop kinematic bicycle."""
import numpy as np
import pytest

from stgat_hrl_ros.core.control.tracker import (
    WHEELBASE,
    SpeedController,
    StanleyParams,
    make_command,
    stanley_steer,
    tracking_errors,
)
from stgat_hrl_ros.core.frenet import FrenetFrame, RouteFollower
from stgat_hrl_ros.core.types import CMD, EGO, EGO_FIELDS, MAX_ACCEL, MAX_BRAKE, MAX_STEER


def ego_state(x, y, yaw, v):
    e = np.zeros(len(EGO_FIELDS))
    e[EGO["x"]], e[EGO["y"]], e[EGO["yaw"]], e[EGO["speed"]] = x, y, yaw, v
    e[EGO["length"]], e[EGO["width"]] = 5.0, 2.0
    return e


def bicycle_step(e, steer, accel, dt=0.1):
    beta = np.arctan(0.5 * np.tan(steer))
    v = max(0.0, e[EGO["speed"]] + accel * dt)
    e = e.copy()
    e[EGO["x"]] += v * np.cos(e[EGO["yaw"]] + beta) * dt
    e[EGO["y"]] += v * np.sin(e[EGO["yaw"]] + beta) * dt
    e[EGO["yaw"]] += v * np.sin(beta) / (WHEELBASE / 2) * dt
    e[EGO["speed"]] = v
    e[EGO["steer"]] = steer
    return e


def test_tracking_errors_eq6_numbers():
    f = FrenetFrame(np.array([[0.0, 0.0], [100.0, 0.0]]))
    s, D, phi, D_pre, phi_pre = tracking_errors(f, 10.0, 1.0, 0.1, speed=10.0, preview_s=1.0)
    assert (s, D, phi) == pytest.approx((10.0, 1.0, 0.1))
    assert D_pre == pytest.approx(1.0 + 10.0 * np.sin(0.1))   # 10 m ahead along heading 0.1
    assert phi_pre == pytest.approx(0.1)


def test_stanley_converges_onto_a_circle():
    th = np.linspace(-0.5, 1.5 * np.pi, 400)      # open 3/4 ring, CCW (a left curve)
    f = FrenetFrame(np.stack([30 * np.cos(th), 30 * np.sin(th)], 1))
    e = ego_state(31.5, 0.0, np.pi / 2 + 0.2, 8.0)        # 1.5 m outside, 0.2 rad off
    ds = []
    for _ in range(150):
        steer, _ = stanley_steer(f, e, StanleyParams())
        e = bicycle_step(e, steer, 0.0)
        ds.append(abs(float(f.to_frenet(e[[0, 1]])[1])))
    assert max(ds[-50:]) < 0.25       # settled within 25 cm on a 30 m radius at 8 m/s


def test_speed_controller_splits_throttle_and_brake():
    sc = SpeedController()
    thr, brk = sc.pedals(sc.accel_command(5.0, 10.0), 5.0, 10.0)
    assert thr > 0 and brk == 0
    sc.reset()
    thr, brk = sc.pedals(sc.accel_command(10.0, 2.0), 10.0, 2.0)
    assert thr == 0 and brk > 0
    thr, brk = sc.pedals(0.0, 0.0, 0.0)            # standing with a zero target: hold the brake
    assert thr == 0 and brk >= 0.3


def test_make_command_normalises_and_clips():
    c = make_command(MAX_STEER * 2, 1.5, -1.0, -3)
    assert c[CMD["steer"]] == 1.0 and c[CMD["throttle"]] == 1.0 and c[CMD["brake"]] == 0.0
    assert c[CMD["turn_signal"]] == -1.0
    assert MAX_BRAKE > MAX_ACCEL > 0


# ------------------------------------------------------------------ standoff release (StallBreaker)
def _breaker(**kw):
    from stgat_hrl_ros.core.control.shield import StallBreaker, StallBreakerParams

    b = StallBreaker(StallBreakerParams(**{"stall_s": 4.0, **kw}))
    line = np.stack([np.arange(0.0, 200.0), np.zeros(200)], axis=1)     # straight route along +x
    b.reset(RouteFollower(line), [(100.0, 120.0)])                      # one yield zone at 100-120 m
    return b


def _drive(b, x, seconds, plan_v=5.0, mct=float("inf"), aeb=False, v=0.0, t0=0.0):
    """Call apply every 0.1 s with the ego standing at x; returns the commands."""
    out = []
    for k in range(int(round(seconds * 10))):
        cmd = make_command(0.1, 0.0, 0.8, 0)
        b.apply(cmd, t0 + 0.1 * k, ego_state(x, 0.0, 0.0, v), plan_v, mct, aeb)
        out.append(cmd)
    return out


def test_stall_breaker_creeps_after_stall_s_for_hold_s():
    from stgat_hrl_ros.core.risk import A_LAUNCH

    b = _breaker(hold_s=3.0)
    cmds = _drive(b, 40.0, 8.0)
    acting = [c[CMD["brake"]] == 0.0 for c in cmds]
    first = acting.index(True)
    assert first == 39                            # the 40th frame at rest: 4.0 s
    c = cmds[first]
    assert c[CMD["throttle"]] == pytest.approx(A_LAUNCH / MAX_ACCEL)   # the launch the AEB checked
    assert c[CMD["steer"]] == pytest.approx(make_command(0.1, 0, 0, 0)[CMD["steer"]])  # steering kept
    assert b.p.a_creep == A_LAUNCH
    # a creep lasts hold_s (30 frames); the ego here never moves, so it is still stalled and the
    # next release starts on frame 69: two releases in 8 s, every frame from the 40th on acting
    assert b.releases == 2 and all(acting[first:])


@pytest.mark.parametrize("what", ["aeb", "box_on_launch", "plan_stops", "before_yield_zone", "moving_fast"])
def test_stall_breaker_objections(what):
    b = _breaker()
    x = 80.0 if what == "before_yield_zone" else 40.0    # 20 m before the zone: waiting there is the rule
    kw = {"aeb": {"aeb": True}, "box_on_launch": {"mct": 2.5}, "plan_stops": {"plan_v": 1.0},
          "before_yield_zone": {}, "moving_fast": {"v": 3.5}}[what]
    assert all(c[CMD["brake"]] == 0.8 for c in _drive(b, x, 10.0, **kw)) and b.releases == 0


def test_stall_breaker_acts_inside_a_yield_zone_and_any_objection_ends_a_creep():
    b = _breaker(hold_s=3.0)
    assert _drive(b, 110.0, 4.0)[-1][CMD["brake"]] == 0.0        # inside the zone, standing: released
    assert _drive(b, 110.0, 0.1, aeb=True, t0=4.0)[0][CMD["brake"]] == 0.8
    assert _drive(b, 110.0, 0.1, t0=4.1)[0][CMD["brake"]] == 0.0  # still stalled: released again
    assert b.releases == 2


def test_stall_breaker_off_and_bad_params():
    from stgat_hrl_ros.core.control.shield import StallBreakerParams
    from stgat_hrl_ros.core.control.wcsac_controller import WCSACControllerParams

    b = _breaker(stall_s=0.0)
    assert not b.enabled and all(c[CMD["brake"]] == 0.8 for c in _drive(b, 40.0, 10.0))
    with pytest.raises(ValueError, match="hold_s"):
        StallBreakerParams(hold_s=-1.0)
    with pytest.raises(ValueError, match="a_creep"):
        StallBreakerParams(a_creep=MAX_ACCEL + 1)
    with pytest.raises(ValueError, match="needs the AEB"):
        WCSACControllerParams(stall_s=4.0, aeb_time=0.0)
