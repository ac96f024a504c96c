"""The played-consistent hip (marcha.optimize.consistent) and the CoM-tracking fitness ([ga] fitness = 1)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from marcha.gait import params
from marcha.gait import reference as gait
from marcha.model import kinematics as kin
from marcha.optimize import consistent, ga_fitness, ga_ik, ga_setup, gait_run, instants
from marcha.optimize.played import played_figures
from marcha.optimize.walks import walk_joints


@pytest.fixture(scope="module")
def ref():
    return gait.reference(params.GaitParams(Zy=0.0, Zx=0.0))   # the ZMP at the footprint's centre


def instant_error(r: gait.GaitRef) -> np.ndarray:
    q = consistent.ik_walk(r.hip, r.foot)
    return np.linalg.norm(consistent.instant_zmp(r, q, r.hip) - r.zmp, axis=1)


def test_ik_walk_equals_ik_legs(ref):
    q = consistent.ik_walk(ref.hip[::97], ref.foot[::97])
    for k, i in enumerate(range(0, len(ref), 97)):
        qr, ql = ga_ik.ik_legs(ref.hip[i], ref.foot[i])
        assert np.allclose(q[k], np.concatenate([qr[0], ql[0]]), atol=1e-12)


def test_instant_zmp_of_a_still_pose_is_its_com(ref):
    """No motion: the multi-body ZMP is the CoM's floor projection at every instant."""
    n = 5
    hip, feet = np.repeat(ref.hip[:1], n, 0), np.repeat(ref.foot[:1], n, 0)
    q = consistent.ik_walk(hip, feet)
    r = replace(ref, hip=hip, foot=feet, t=ref.t[:n], zmp=ref.zmp[:n])
    z = consistent.instant_zmp(r, q, hip)
    c = kin.com(q[0, :5], q[0, 5:], hip[0])
    assert np.allclose(z, c[None, :2], atol=1e-9)


def test_correction_drives_the_multibody_zmp_to_the_reference(ref):
    """Default walk: plain IK at the cart-table hip misses the ZMP reference by 11.8 mm mean at
    instant resolution; one correction 3.9 mm, two 1.4 mm (docs/optimizer.md)."""
    e = [instant_error(consistent.corrected_reference(ref, k)) for k in (0, 1, 2)]
    means = [float(x.mean()) for x in e]
    assert means[0] > 10.0
    assert means[1] < 0.4 * means[0] and means[1] < 4.5
    assert means[2] < 0.45 * means[1] and means[2] < 1.6
    assert float(e[2].max()) < 4.0


def test_correction_changes_only_the_hip_xy_and_starts_and_ends_at_rest(ref):
    rc = consistent.corrected_reference(ref, 2)
    assert consistent.corrected_reference(ref, 0) is ref
    assert np.array_equal(rc.hip[:, 2], ref.hip[:, 2]) and np.array_equal(rc.foot, ref.foot)
    assert np.array_equal(rc.zmp, ref.zmp) and np.array_equal(rc.q_right, ref.q_right)
    d = np.abs(rc.hip[:, :2] - ref.hip[:, :2])
    assert d.max() > 5.0                            # it does move the hip (the CoM-hip offset, ~9 mm in x)
    assert np.abs(rc.hip_vel[[0, -1], :2]).max() < 0.05     # mm/s: the correction has the rest shifts too
    dt = gait.sample_period(ref.params)
    x = np.concatenate([rc.hip[:1], rc.hip, rc.hip[-1:]])[:, :2]
    assert np.allclose(rc.hip_acc[:, :2], (x[2:] - 2 * x[1:-1] + x[:-2]) / dt ** 2)


def test_corrected_ik_walk_plays_closer_to_the_reference():
    """The played trajectory (marcha.optimize.played, the firmware's timing) of the IK walk at the hip
    corrected twice has well under half the plain IK's mean ZMP error (the consistent-report table of
    docs/optimizer.md: 11.2 -> 1.6 mm)."""
    d = params.default_params()          # the defaults correct the hip twice (correct = 2)
    base = params.ParamSet(d.gait.replace(Zy=0.0, Zx=0.0), d.ga)   # the ZMP at the footprint's centre
    plain = played_figures(*walk_joints(params.ParamSet(base.gait, base.ga.replace(correct=0)), "ik")).summary()
    ps = params.ParamSet(base.gait, base.ga.replace(correct=2))
    corr = played_figures(*walk_joints(ps, "ik")).summary()
    assert plain["zmp_mean_mm"] > 11.0
    assert corr["zmp_mean_mm"] < 0.35 * plain["zmp_mean_mm"]


def test_com_fitness_is_the_com_distance_plus_its_second_difference():
    refs = instants.sway_refs(n=3)
    fp = ga_setup.ga_fixed(ga_setup.ga_params(fitness=1, w_acc=2.0, W=4.0, w_tilt=10.0, max_step=0.0))
    assert fp.flags & ga_setup.FLAG_COM and fp.w_acc_q16 == 2 * 65536
    r = refs[1]
    g0 = np.concatenate([np.zeros(8, dtype=np.int64), ga_setup.um_from_mm(r.hip)])
    with pytest.raises(ValueError, match="com_target"):
        ga_fitness.fitness_batch(r, fp, g0)
    _, t0 = ga_fitness.fitness_batch(r, replace(fp, flags=fp.flags & ~ga_setup.FLAG_COM), g0)
    target = t0.com[0] + np.array([3.0, -4.0, 0.0])
    prev = np.array([[1.0, 0.5], [0.2, 0.0]])
    r = replace(r, com_target=target, prev_dev=prev)
    f, t = ga_fitness.fitness_batch(r, fp, g0)
    dev = t.com[0, :2] - target[:2]
    expect = np.hypot(*dev) + 2.0 * np.hypot(*(dev - 2 * prev[0] + prev[1]))
    assert t.zmp_err[0] == pytest.approx(expect, abs=1e-9)
    assert np.hypot(*dev) == pytest.approx(5.0, abs=1e-9)
    foot = 4.0 * t.foot_err[0].sum() / 2 + 10.0 * np.sin(np.radians(t.tilt_deg[0])).sum() / 2
    assert f[0] == int(np.floor((expect + foot) * 1000.0))


def test_com_fitness_gate_keeps_the_pose_on_its_target():
    """With the targets the IK poses' own CoM, every instant's reference pose is on target: the gate
    keeps it (1 evaluation) and the GA returns the IK walk at the reference hip."""
    base = params.default_params()
    p = base.gait.replace(k=2)
    ps = params.ParamSet(p, base.ga.replace(fitness=1, warm_start=0, max_step=0.0))
    ref, refs = consistent.gait_refs(ps)
    run = gait_run.optimize_gait(refs, ps.ga)
    assert all(r.skipped and r.evals == 1 for r in run.results)
    assert np.allclose(run.hip, ref.hip, atol=1e-3)


def test_com_fitness_gait_refs_and_bad_values():
    base = params.default_params()
    ps = params.ParamSet(base.gait.replace(k=2), base.ga.replace(fitness=1, correct=1))
    ref, refs = consistent.gait_refs(ps)
    com = consistent.com_targets(ref)
    assert np.array_equal(refs[7].com_target, com[7]) and refs[7].prev_dev is None
    assert np.allclose(refs[7].hip, ref.hip[7])
    with pytest.raises(params.ParamError, match="fitness"):
        params.make("ga", {"fitness": 2})
    with pytest.raises(params.ParamError, match="correct"):
        params.make("ga", {"correct": 5})


# ---------------------------------------------------------------- the windowed correction (the planner's)
def test_window_ranges_shrink_and_reach_the_walk_ends_within_the_rest_phase():
    n, s_start, p = 505, 24, 58
    rng = consistent.window_ranges(n, 160, 240, 2, p, s_start)
    assert rng == [(160 - 2 * 59, 240 + 2 * 59), (160 - 59, 240 + 59)]
    assert consistent.window_ranges(n, 80, 160, 2, p, s_start) == [(0, 160 + 118), (0, 160 + 59)]  # 80 - 59 <= S0
    assert consistent.window_ranges(n, 400, 480, 2, p, s_start)[0] == (400 - 118, n)


def test_windowed_correction_is_the_whole_walk_one_with_the_kernel_truncated(ref, monkeypatch):
    """With P = K (the kernel untruncated) the windows stitch to corrected_reference exactly; at the
    default P = ceil(K / 2) within 0.5 mm (the truncated kernel's tail; 0.26 mm measured, at the
    walk's end), and the windowed walk's own multi-body ZMP error is no worse."""
    whole = consistent.corrected_reference(ref, 2)
    win = consistent.windowed_reference(ref, 2)
    _, k = gait.cart_table_kernel(ref.params)
    assert consistent.window_margin(ref) == (k + 1) // 2 == 58
    d = np.abs(win.hip - whole.hip)
    assert d[:, 2].max() == 0.0
    assert 0.05 < d[:, :2].max() < 0.5
    e_win, e_whole = instant_error(win), instant_error(whole)
    assert e_win.mean() < e_whole.mean() + 0.05 and e_win.max() < e_whole.max() + 0.1
    monkeypatch.setattr(consistent, "window_margin", lambda r, robot=None: k)
    exact = consistent.windowed_reference(ref, 2)
    assert np.abs(exact.hip - whole.hip).max() < 1e-9
    # a window's neighbour samples (pad = 1) are the next and previous windows' own
    w = ref.params.samples_per_step
    mid = consistent.correction_window(ref, 2, w, 2 * w, pad=1)
    assert np.abs(mid[0] - (exact.hip[w - 1, :2] - ref.hip[w - 1, :2])).max() < 0.05


# ---------------------------------------------------------------- the ZMP under the sole (docs/optimizer.md "Joint step")
def _variant(name: str) -> params.ParamSet:
    from marcha.codegen.consistent_doc import _ps
    return _ps(name)


def _played_targets(ref, q, hip) -> dict:
    pl = played_figures(ref, q, hip).summary()
    s = gait_run.summary(instants.refs_from_gait(ref), q[:, :5], q[:, 5:], hip)
    return {**pl, "foot": s["foot_max_mm"], "tilt": s["tilt_max_deg"],
            "step": float(np.degrees(np.abs(np.diff(q, axis=0))).max())}


def assert_played_targets(f: dict) -> None:
    """Issue 14's targets on the played trajectory."""
    assert f["inside_pct"] == 100.0 and f["margin_min_mm"] >= 10.0
    assert f["zmp_mean_mm"] <= 8.0 and f["zmp_max_mm"] <= 25.0
    assert f["foot"] <= 1.0 and f["tilt"] <= 2.0 and f["step"] <= 1.0


def test_zmp_under_the_sole_brings_the_corrected_ik_walk_under_1_deg():
    """The corrected IK walk of played.toml needs more than 1.5 deg per instant (the knee of the leg
    about to swing, at the double support's end); with the ZMP under the sole (played_sole.toml:
    Zy 10, Zx 20) no joint of it needs 1 deg, and every played target holds; each field alone does not."""
    from marcha.codegen.consistent_doc import step_breakdown
    ref, q, hip = walk_joints(_variant("played"), "ik")
    b = step_breakdown(ref, q)
    assert b["max"] > 1.5 and b["joint"].endswith("knee") and "double support" in b["phase"]
    ps = _variant("played_sole")
    assert (ps.gait.Zy, ps.gait.Zx, ps.ga.max_step, ps.ga.correct) == (10.0, 20.0, 1.0, 2)
    sole = walk_joints(ps, "ik")
    f = _played_targets(*sole)
    assert_played_targets(f)
    assert step_breakdown(sole[0], sole[1])["over1"] == 0
    for one in ({"Zy": 10.0}, {"Zx": 20.0}):
        half = params.ParamSet(ps.gait.replace(**{"Zy": 0.0, "Zx": 0.0, **one}), ps.ga)
        assert step_breakdown(*walk_joints(half, "ik")[:2])["max"] > 1.05


@pytest.mark.parametrize("seed", [1, 5])
def test_played_sole_ga_meets_every_played_target(seed):
    """The GA of played_sole.toml (CoM tracking, max_step 1) on the default gait with the ZMP under the
    sole: every played target of issue 14, the joint step included (docs/optimizer.md, seeds 1-5)."""
    ps = _variant("played_sole")
    ref, q, hip = walk_joints(params.ParamSet(ps.gait, ps.ga.replace(seed=seed)), "optimized")
    assert_played_targets(_played_targets(ref, q, hip))


def test_played_sole_physics_walk_is_the_played_walks():
    """The nominal physics walk of the corrected IK walk with the ZMP under the sole: no fall, forward
    travel within 5 % and the CoP-ZMP error within 1 mm of the played.toml walk's."""
    from marcha.physics.walk import play, trajectory
    from marcha.physics.walk_figures import metrics
    m = [metrics(play(trajectory(*walk_joints(_variant(v), "ik"), "ik"))) for v in ("played", "played_sole")]
    assert not m[0]["fell"] and not m[1]["fell"]
    assert abs(m[1]["forward_mm"] - m[0]["forward_mm"]) < 0.05 * m[0]["forward_mm"]
    assert m[1]["cop_err_mean_mm"] < m[0]["cop_err_mean_mm"] + 1.0
