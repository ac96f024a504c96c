"""The one host model of lib/app's walk playback (marcha.gait.playback) and its two users."""
import numpy as np
import pytest

from marcha.codegen import playback as vec
from marcha.gait import params, playback
from marcha.gait import reference as gait
from marcha.optimize import played, walks


def test_ticks_follow_the_firmware_timing_across_window_ends():
    # 3 windows of 7 instants of 13.3 ms (a window is 93.1 ms: its ends fall between ticks)
    tk = playback.ticks(21, 7, 13300)
    assert len(tk.t_us) == 28 and tk.t_us[-1] == 270000        # ticks before 3 x 93.1 = 279.3 ms
    # 90 ms: window 0, instant 6 (79.8 .. 93.1 ms), its last: moving to instant 7, window 1's first
    assert (tk.i0[9], tk.i1[9]) == (6, 7) and tk.frac[9] == pytest.approx((90000 - 79800) / 13300)
    # 100 ms: window 1 (from 93.1 ms), instant 0 -> 1
    assert (tk.i0[10], tk.i1[10]) == (7, 8) and tk.frac[10] == pytest.approx(6900 / 13300)
    # 270 ms: window 2's last instant, the final one: it stays
    assert (tk.i0[27], tk.i1[27]) == (20, 20)
    # the walk is one line through its instants: the goal of a ramp is the time in instants
    x = np.arange(21.0)
    np.testing.assert_allclose(tk.at(x)[:27], tk.t_us[:27] / 13300.0, atol=1e-12)
    with pytest.raises(ValueError, match="inst_us 0"):
        playback.ticks(21, 7, 0)


def test_a_short_last_window_plays_the_final_instant_to_its_end():
    # the planner fills the last window with the final sample: 505 instants in 7 windows of 80
    p = params.GaitParams()
    n = gait.sample_count(p)
    tk = playback.ticks(n, p.samples_per_step, playback.sample_period_us(p))
    assert playback.sample_period_us(p) == 12500 and len(tk.t_us) == 700
    last = tk.t_us > (n - 1) * 12500
    assert (tk.i0[last] == n - 1).all() and (tk.i1[last] == n - 1).all()


def test_float_and_integer_playback_agree_within_one_bam():
    for c, (steps, n, inst_us) in enumerate(vec.CASES):
        q = vec.instants(steps, n, 14 + c)
        g = playback.goals_bam(q, n, inst_us)
        f = playback.ticks(len(q), n, inst_us).at(q.astype(float))
        assert np.abs(g - f).max() < 1.0
        assert (np.abs(g) < 2 ** 31).all()


def test_played_and_physics_goals_are_the_same_playback():
    # the physics playback's goal units are the played trajectory's goals (unquantized), clamped and
    # through the joint map, tick for tick, up to the trajectory's last instant
    from marcha.physics.model import joint_limits_rad
    from marcha.physics.walk import tick_goals, trajectory
    from marcha.physics.world import World
    from marcha.model import kinematics as kin
    ref, q, hip = walks.walk_joints(params.default_params(), "ik")
    traj = trajectory(ref, q, hip, "ik")
    w = World()
    g = tick_goals(traj, w)
    tt = played.tick_trajectory(ref.params, q, hip, quantize=False)
    assert len(g) == 631 and len(tt.t) == 700
    lo = np.concatenate([joint_limits_rad(kin.RIGHT)[0], joint_limits_rad(kin.LEFT)[0]])
    hi = np.concatenate([joint_limits_rad(kin.RIGHT)[1], joint_limits_rad(kin.LEFT)[1]])
    want = np.array([w.joint_to_units(row) for row in np.clip(tt.q[:631], lo, hi)])
    assert np.array_equal(g, want)
    # the tick at 0.99 s moves into window 1 in both (no hold of instant 79)
    k = 99
    assert tt.sample[k] == 79
    np.testing.assert_allclose(tt.q[k], q[79] + 0.2 * (q[80] - q[79]), atol=1e-12)
