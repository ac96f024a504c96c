"""The footstep sequence of the gait reference (marcha.gait.footsteps, docs/gait.md "Footsteps"):
the formula's fill gives today's reference bit for bit; commanded walks and the pivot turn keep the
reference's properties (feet on their footprints, continuity, the ZMP inside the support polygon)."""
import math

import numpy as np
import pytest

from marcha.codegen import gait as gait_vectors
from marcha.gait import footsteps as fs
from marcha.gait import reference as gait
from marcha.gait import polygon
from marcha.gait.params import GaitParams
from marcha.model import kinematics as model

VEC = gait_vectors.vector_params()


def _same(a: gait.GaitRef, b: gait.GaitRef, exact: bool):
    for name in ("t", "step", "phase", "support", "hip", "hip_vel", "hip_acc", "foot", "zmp", "phase_human",
                 "q_right", "q_left"):
        x, y = getattr(a, name), getattr(b, name)
        if exact:
            assert np.asarray(x).tobytes() == np.asarray(y).tobytes(), name
        else:
            np.testing.assert_allclose(x, y, atol=1e-9, err_msg=name)


@pytest.mark.parametrize("name", sorted(VEC))
def test_the_formula_fill_is_the_formula(name):
    p = VEC[name]
    steps = fs.from_params(p)
    assert steps.k == p.k and steps.x[0] == 0.0 and steps.y[0] == p.Lcp
    for j in range(-1, p.k + 1):
        f = steps.support(j)
        want = gait.footprint(p, min(max(j, 0), p.k - 1))
        assert f[0] == (0.0 if j < 0 else want[0])
        assert abs(f[1]) == p.Lcp
    # the whole reference from the sequence: the formula's (the hip_mode 0 hip's advance is computed
    # from the footprints, equal up to rounding)
    _same(gait.reference(p), gait.reference(p, steps=steps), exact=False)


def test_commanded_straight_walk_is_the_formula():
    p = GaitParams()
    steps = fs.commanded(p, [fs.StepCommand(p.Lp / 2.0)] * p.k)
    np.testing.assert_allclose(steps.x, fs.from_params(p).x, atol=1e-12)
    np.testing.assert_allclose(steps.y, fs.from_params(p).y, atol=1e-12)
    _same(gait.reference(p), gait.reference(p, steps=steps), exact=False)


def _walk(p, cmds):
    steps = fs.commanded(p, cmds)
    return steps, gait.reference(p, steps=steps)


P = GaitParams(k=8)
TURN = [fs.StepCommand(20.0, 0.0, 8.0)] * 3 + [fs.StepCommand(-15.0, 10.0, -6.0)] * 3 + [fs.StepCommand(0.0, -10.0, 0.0)] * 2


def test_pivot_turn_geometry():
    steps, ref = _walk(P, TURN)
    s0, n = gait.start_samples(P), P.samples_per_step
    for j in range(P.k - 1):
        sup = model.RIGHT if j % 2 == 0 else model.LEFT
        idx = np.nonzero((ref.step == j) & (ref.phase == gait.PHASE_DOUBLE))[0]
        land = steps.support(j + 1)
        # the landing foot keeps its footprint; the trailing foot stays on its circle about it and
        # ends turned by the step's turn
        assert np.all(ref.foot[idx, 1 - sup] == land)
        r = np.hypot(*(ref.foot[idx, sup, :2] - land[:2]).T)
        np.testing.assert_allclose(r, np.hypot(*(steps.support(j) - land)[:2]), atol=1e-9)
        a0 = math.atan2(*(steps.support(j) - land)[1::-1])
        a_end = math.atan2(*(steps.liftoff(j) - land)[1::-1])
        assert (a_end - a0) == pytest.approx(-steps.turn[j], abs=1e-12)
        # the next swing lifts it off from there
        nxt = np.nonzero(ref.step == j + 1)[0][0]
        np.testing.assert_allclose(ref.foot[nxt, sup], steps.liftoff(j), atol=1e-9)
        assert s0 + (j + 1) * n == nxt


def test_commanded_walk_properties():
    steps, ref = _walk(P, TURN)
    # continuity sample to sample: feet, ZMP and hip move by at most what the grid allows
    dt = gait.sample_period(P)
    assert np.abs(np.diff(ref.foot, axis=0)).max() < 450.0 * dt       # < 450 mm/s anywhere
    assert np.abs(np.diff(ref.zmp, axis=0)).max() < 600.0 * dt
    assert np.abs(np.diff(ref.hip[:, :2], axis=0)).max() < 400.0 * dt
    # the ZMP reference inside the support polygon at every sample, the support foot on the floor
    assert all(polygon.inside_polygon(ref.zmp[i], ref.poly[i]) for i in range(len(ref)))
    for j in range(P.k):
        sup = model.RIGHT if j % 2 == 0 else model.LEFT
        idx = np.nonzero((ref.step == j) & (ref.phase == gait.PHASE_SINGLE))[0]
        assert np.all(ref.foot[idx, sup] == steps.support(j))
    # starts and ends standing at rest (the rest shifts of hip_mode 1)
    np.testing.assert_allclose(ref.hip_vel[[0, -1], :2], 0.0, atol=0.05)
    np.testing.assert_allclose(ref.zmp[-1], (steps.support(P.k - 1)[:2] + steps.support(P.k)[:2]) / 2, atol=1e-9)


def test_lateral_steps_close_and_never_cross():
    """Step-close: the foot on the side of the travel steps out by 2 Lcp + 2 lateral, the other closes to 2 Lcp."""
    p = GaitParams(k=6)
    for lat in (12.0, -12.0):
        steps = fs.commanded(p, [fs.StepCommand(0.0, lat, 0.0)] * p.k)
        gaps = [abs(steps.support(j + 1)[1] - steps.support(j)[1]) for j in range(-1, p.k)]
        assert min(gaps) == pytest.approx(2 * p.Lcp)
        assert max(gaps) == pytest.approx(2 * p.Lcp + 2 * abs(lat))
        # the walk ends standing side by side, moved by 2 lateral for every step the travel's side led
        lead = sum(1 for j in range(p.k - 1) if (j % 2 == 0) == (lat > 0))
        travel = (steps.support(p.k)[1] + steps.support(p.k - 1)[1]) / 2
        assert travel == pytest.approx(2 * lat * lead)


def test_a_bad_sequence_is_refused():
    s = fs.from_params(GaitParams())
    with pytest.raises(ValueError, match="placements"):
        fs.Footsteps(s.x[:-1], s.y, s.turn).check()
    with pytest.raises(ValueError, match="turn must be 0"):
        fs.Footsteps(s.x, s.y, np.r_[s.turn[:-1], 0.1]).check()
