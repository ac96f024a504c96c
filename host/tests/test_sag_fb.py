"""The sag feedback (marcha.gait.sag_fb, the twin of lib/sag_ff sag_fb_*) in the physics playback."""
from dataclasses import replace

import numpy as np
import pytest

from marcha.gait import sag_fb
from marcha.gait.paramfile import check_app_table
from marcha.gait.params import default_params
from marcha.optimize import sag
from marcha.optimize.walks import walk_joints
from marcha.physics.walk import play, trajectory
from marcha.physics.walk_figures import metrics
from marcha.physics.variant import Variant


def test_sag_fb_is_an_app_parameter_with_its_range():
    assert check_app_table({})["sag_fb"] == 100   # the default: on, with sag_ff 100
    assert check_app_table({"sag_fb": 100})["sag_fb"] == 100
    with pytest.raises(ValueError, match="sag_fb"):
        check_app_table({"sag_fb": 101})


def test_feedback_inputs_only_when_both_gains_are_on():
    ps = default_params()
    ref, q, hip = walk_joints(ps, "ik")
    assert sag.feedback_inputs(ref, q, hip, {"sag_ff": 100}) is None
    assert sag.feedback_inputs(ref, q, hip, {"sag_fb": 100}) is None
    sp = sag.feedback_inputs(ref, q, hip, {"sag_ff": 100, "sag_fb": 100})
    assert sp.duty_q7.shape == q.shape and np.abs(sp.duty_q7).max() > 20   # the stance knee: > 0.15 of stall


def _walk(slope_factor: float, fb: int):
    d = default_params()   # the 6-step IK walk of the former defaults (the ZMP at the footprint's centre)
    ps = d.__class__(d.gait.replace(Zy=0.0, Zx=0.0), d.ga)
    ref, q, hip = walk_joints(ps, "ik")
    app = check_app_table({"servo_slope": 32, "sag_ff": 100, "sag_fb": fb})   # the factory slope, as the world below
    traj = trajectory(ref, sag.compensate(ref, q, hip, app), hip, "ik", sag.feedback_inputs(ref, q, hip, app))
    v = Variant("soft", slope_factor=slope_factor, compliance=(1, 32, 32))
    pb = play(traj, v, stop_on_fall=False)
    return pb, metrics(pb)


def test_feedback_finds_servos_half_as_stiff_and_restores_the_swing():
    pb0, off = _walk(2.0, 0)
    pb, on = _walk(2.0, 100)
    assert pb0.sag_slopes is None
    # the estimate of both legs near the servos' 64 (from 32) after the walk's first steps
    s = pb.sag_slopes
    assert 52.0 <= s[-1].min() and s[-1].max() <= 70.0
    assert s[0].tolist() == [32.0, 32.0]
    # the swing foot lifts as planned again and the CoP follows the ZMP more closely
    assert off["swing_achieved_mean_mm"] < 0.5 * off["swing_planned_mm"]
    assert on["swing_achieved_mean_mm"] >= 0.4 * on["swing_planned_mm"]   # the 6-step IK walk: 5.1 of 10 mm
    assert on["swing_achieved_mean_mm"] > 2.0 * off["swing_achieved_mean_mm"]
    assert on["cop_err_mean_mm"] < off["cop_err_mean_mm"]
    assert not on["fell"]


def test_feedback_stays_at_the_parameter_slope_in_the_nominal_world():
    pb, m = _walk(1.0, 100)
    assert np.abs(pb.sag_slopes[-1] - 32.0).max() <= 3.0   # within 10 % (the 6-step IK walk: 31.2 / 29.6)
    assert not m["fell"]


def test_twin_rejects_nothing_silently_out_of_range():
    s = sag_fb.SagFb(sag_fb.FfConfig(), 100)
    assert s.read(10, sag_fb.READ_OK, 0) == 0
    assert s.correction_bam(10, 10000) == 0
    assert s.slope_q8 == [32 * 256, 32 * 256]
