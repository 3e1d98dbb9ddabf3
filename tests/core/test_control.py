"""Stanley/PI tracker and eq. 6 tracking errors on a closed-loop kinematic bicycle."""
import numpy as np
import pytest

from stgat_hrl_ros.core.control import (WHEELBASE, SpeedController, StanleyParams, make_command,
                                        stanley_steer, tracking_errors)
from stgat_hrl_ros.core.frenet import FrenetFrame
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
