"""The played trajectory's figures (marcha.optimize.played): firmware timing and multi-body ZMP."""
import numpy as np
import pytest

from marcha.gait import params
from marcha.gait import reference as gait
from marcha.model import kinematics as kin
from marcha.model.robot import ROBOT
from marcha.optimize import played, walks

DEF = params.GaitParams()


def test_tick_trajectory_interpolates_across_window_ends():
    # joint 0 = the sample index: at every tick the goal is the linear interpolation at the tick
    # (10 ms ticks, 12.5 ms instants), over a window's last instant into the next window's first
    p = DEF
    n = gait.sample_count(p)
    q = np.zeros((n, 10))
    q[:, 0] = np.arange(n) * 1e-3
    tt = played.tick_trajectory(p, q, np.zeros((n, 3)), quantize=False)
    dt = gait.sample_period(p)
    assert dt == pytest.approx(0.0125)
    np.testing.assert_allclose(tt.q[:5, 0] * 1e3, [0.0, 0.8, 1.6, 2.4, 3.2], atol=1e-9)
    # window 0 spans 80 instants = 1 s; the tick at 0.99 s lies in its last instant (0.9875..1.0):
    # 0.2 of the way to instant 80, window 1's first (lib/app held instant 79 there until issue 14)
    k = int(round(0.99 / played.TICK_S))
    assert tt.q[k, 0] * 1e3 == pytest.approx(79.2)
    assert tt.q[k + 1, 0] * 1e3 == pytest.approx(80.0)            # 1.00 s: the next window's first
    # the walk as one line: every tick's goal is the sample index at its time, up to the final sample
    w_end = (n - 1) * dt
    inside = tt.t <= w_end + 1e-9
    np.testing.assert_allclose(tt.q[inside, 0] * 1e3, tt.t[inside] / dt, atol=1e-9)
    np.testing.assert_allclose(tt.q[~inside, 0] * 1e3, n - 1)      # then the final sample
    assert (~inside).sum() == 700 - 631
    assert len(tt.t) == 700        # 7 windows of 80 instants, ticks 0 .. 6.99 s (at 7 s the walk is done)
    assert tt.sample[k] == 79 and tt.sample[-1] == n - 1


def test_quantization_is_the_servo_unit():
    n = gait.sample_count(DEF)
    q = np.full((n, 10), np.radians(10.0))
    tt = played.tick_trajectory(DEF, q, np.zeros((n, 3)))
    units = np.degrees(tt.q) * played.UNITS_PER_DEG
    np.testing.assert_allclose(units, np.round(units), atol=1e-9)
    assert np.degrees(tt.q[0, 0]) == pytest.approx(34 / played.UNITS_PER_DEG)   # 10 deg = 34.1 units -> 34


def test_constant_velocity_gives_the_static_zmp():
    # a pose carried at constant velocity: no acceleration, the ZMP is the CoM's floor projection
    qr, ql = np.radians([0, 10, -20, 10, 0]), np.radians([0, -10, 20, -10, 0])
    k = 50
    hips = np.array([[100.0 * 0.01 * i, 30.0 * 0.01 * i, 200.0] for i in range(k)])
    c = np.array([kin.link_centres(qr, ql, h) for h in hips])
    m = kin.link_masses()
    z = played.multibody_zmp(c, m, 0.01)
    com = np.array([kin.com(qr, ql, h) for h in hips])
    # inside (the first and last rows see the standing extension: a velocity step)
    np.testing.assert_allclose(z[1:-1], com[1:-1, :2], atol=1e-6)
    assert np.abs(z[0] - com[0, :2]).max() > 1.0


def test_sinusoid_matches_the_analytic_zmp():
    # one point mass at height z, x = A sin(w t): ZMP x = x (1 + z w^2 / g); the second difference at
    # h = 10 ms underestimates the acceleration by (w h)^2 / 12 = 3.3e-4 of it: < 0.01 mm here
    a, z, w, h = 30.0, 200.0, 2 * np.pi, 0.01
    t = np.arange(0, 2.0, h)
    x = a * np.sin(w * t)
    c = np.stack([x, np.zeros_like(t), np.full_like(t, z)], 1)[:, None, :]
    zmp = played.multibody_zmp(c, np.array([1.0]), h, ROBOT.g_mm_s2)
    exact = x * (1 + z * w * w / ROBOT.g_mm_s2)
    err = np.abs(zmp[1:-1, 0] - exact[1:-1])
    assert err.max() < 0.01
    assert np.abs(exact).max() > 50.0          # the dynamic term is large: 24 mm on 30 mm
    # and the multi-body form: two masses at different heights give the mass-weighted combination
    c2 = np.concatenate([c, c + [0.0, 0.0, 100.0]], 1)
    zmp2 = played.multibody_zmp(c2, np.array([1.0, 3.0]), h, ROBOT.g_mm_s2)
    exact2 = x * (1 + (1 * z + 3 * (z + 100.0)) / 4 * w * w / ROBOT.g_mm_s2)
    assert np.abs(zmp2[1:-1, 0] - exact2[1:-1]).max() < 0.02


def test_played_reference_zmp_is_inside_at_the_ends():
    # the unoptimized default walk as the servos receive it: with the rest shifts the multi-body
    # ZMP of the first and the last 0.3 s is well inside the support polygon (the straight ramps
    # put it 70-140 mm outside: the hip left standing at 106 mm/s)
    ref, q, hip = walks.walk_joints(params.default_params(), "reference")
    f = played.played_figures(ref, q, hip)
    k = int(round(0.3 / played.TICK_S))
    assert f.margin[:k].min() > 20.0
    walk_end = int(round(ref.t[-1] / played.TICK_S))
    assert f.margin[walk_end - k:].min() > 10.0
    # without the rest shifts (the straight ramps): 99 and 115 mm outside at the two ends
    ref0, q0, hip0 = walks.walk_joints(params.default_params(), "reference", rest=False)
    f0 = played.played_figures(ref0, q0, hip0)
    assert f0.margin[:k].min() < -50.0 and f0.margin[walk_end - k:walk_end + 1].min() < -50.0
    s = f.summary()
    assert s["ticks"] == 700 and 5.0 < s["zmp_mean_mm"] < 30.0


def test_placement_and_quantization_switches():
    # IK walk (soles on their footprints): placing the body by the stance sole gives the planned
    # hip's figures; the servo unit adds ZMP noise through the 10 ms second difference
    ref, q, hip = walks.walk_joints(params.default_params(), "ik")
    a = played.played_figures(ref, q, hip).summary()
    b = played.played_figures(ref, q, hip, place="stance").summary()
    c = played.played_figures(ref, q, hip, quantize=True).summary()
    assert abs(a["zmp_mean_mm"] - b["zmp_mean_mm"]) < 0.5
    assert c["zmp_mean_mm"] > a["zmp_mean_mm"] + 1.0
    with pytest.raises(ValueError):
        played.played_figures(ref, q, hip, place="floor")
