"""Gait reference (spec 2): properties of the double-precision reference."""
import math

import numpy as np
import pytest

from marcha.gait import reference as gait
from marcha.gait import human
from marcha.gait import human_pose
from marcha.gait import polygon
from marcha.model import kinematics as model
from marcha.codegen import gait as gait_vectors
from marcha.gait import params
from marcha.model.robot import ROBOT

# the default gait with the ZMP at the footprint's centre (Zy = Zx = 0, the defaults before the ZMP
# under the sole): docs/gait.md's figures are its; test_zmp_under_the_sole moves it
DEF = params.GaitParams(Zy=0.0, Zx=0.0)
# the spec's reference (section 2 as written: quintic hip, 50 samples per step, 20 mm foot lift):
# the joint map is fitted on it and the baseline figures of docs/gait.md are its figures
SPEC = DEF.replace(hip_mode=0, samples_per_step=50, Ep=20.0)
OTHER = gait_vectors.vector_params()["OTHER"]
EPS = 1e-7


def boundaries(p):
    """Walk times where a piece of some polynomial ends: phase changes and half steps."""
    out = [p.Tsd]
    for j in range(p.k):
        t0 = p.Tsd + j * p.T
        out += [t0 + p.Tss / 2, t0 + p.Tss, t0 + p.T / 2, t0 + p.T]
    return out[:-1]


@pytest.mark.parametrize("p", [DEF, OTHER], ids=["default", "other"])
def test_continuity_at_every_piece_and_step_boundary(p):
    for tb in boundaries(p):
        a, b = gait.instant(p, tb - EPS), gait.instant(p, tb + EPS)
        np.testing.assert_allclose(a.hip, b.hip, atol=1e-4)
        np.testing.assert_allclose(a.hip_vel, b.hip_vel, atol=1e-3)
        np.testing.assert_allclose(a.hip_acc, b.hip_acc, atol=1e-2)     # Q5 promises C2
        np.testing.assert_allclose(a.foot, b.foot, atol=1e-4)
        # foot velocity (one-sided differences over 1 us on each side): continuous too
        h = 1e-6
        va = (a.foot - gait.instant(p, tb - EPS - h).foot) / h
        vb = (gait.instant(p, tb + EPS + h).foot - b.foot) / h
        np.testing.assert_allclose(va, vb, atol=0.01)
        np.testing.assert_allclose(a.zmp, b.zmp, atol=1e-4)


def test_velocity_and_acceleration_are_the_derivatives():
    p, h = DEF, 1e-5
    for t in np.linspace(0.01, p.Tsd + p.k * p.T - 0.01, 97):
        a, m, b = gait.instant(p, t - h), gait.instant(p, t), gait.instant(p, t + h)
        np.testing.assert_allclose((b.hip - a.hip) / (2 * h), m.hip_vel, atol=1e-3)
        np.testing.assert_allclose((b.hip_vel - a.hip_vel) / (2 * h), m.hip_acc, atol=1e-2)


def test_a_jump_would_be_caught():
    # the continuity check compares both sides: a foot teleport by Lp/2 at a step boundary is big
    p = DEF
    tb = p.Tsd + p.T
    a, b = gait.instant(p, tb - EPS), gait.instant(p, tb + EPS)
    assert not np.allclose(a.foot + [[p.Lp / 2, 0, 0], [0, 0, 0]], b.foot, atol=1e-4)


@pytest.mark.parametrize("p", [DEF, OTHER], ids=["default", "other"])
def test_swing_lands_on_footprint_and_support_stays(p):
    ref = gait.reference(p)
    for j in range(p.k):
        idx = np.nonzero(ref.step == j)[0]
        sup = model.RIGHT if j % 2 == 0 else model.LEFT
        sw = 1 - sup
        fp = gait.footprint(p, j)
        assert np.all(ref.foot[idx, sup] == fp)                       # support foot still, on the floor
        land = np.array([gait.swing_ends(p, j)[1], -fp[1], 0.0])
        dbl = idx[ref.phase[idx] != gait.PHASE_SINGLE]
        assert len(dbl) > 0 and np.all(ref.foot[dbl, sw] == land)    # exactly on its footprint
        assert ref.foot[idx, sw, 2].max() == pytest.approx(p.Ep, abs=0.5 * p.Ep * (2 / p.samples_per_step) ** 2 * 12)
        assert ref.foot[idx, sw, 2].min() >= 0.0
        if j + 1 < p.k:
            np.testing.assert_array_equal(land, gait.footprint(p, j + 1))


@pytest.mark.parametrize("p", [DEF, OTHER], ids=["default", "other"])
def test_zmp_reference_inside_support_polygon(p):
    ref = gait.reference(p)
    assert all(polygon.inside_polygon(ref.zmp[i], ref.poly[i]) for i in range(len(ref)))
    # single support: the sole rectangle, 4 vertices; double support with the feet apart: 6
    assert {len(ref.poly[i]) for i in np.nonzero(ref.phase == gait.PHASE_SINGLE)[0]} == {4}
    assert 6 in {len(ref.poly[i]) for i in np.nonzero(ref.phase == gait.PHASE_DOUBLE)[0]}
    assert not polygon.inside_polygon(np.array([0.0, 0.0]), ref.poly[gait.start_samples(p)])


@pytest.mark.parametrize("p", [DEF, OTHER], ids=["default", "other"])
def test_starts_and_ends_standing(p):
    ref = gait.reference(p)
    for i, x in ((0, 0.0), (-1, (p.k - 1) * p.Lp / 2)):
        np.testing.assert_allclose(ref.foot[i], [[x, -p.Lcp, 0], [x, p.Lcp, 0]], atol=1e-12)
        np.testing.assert_allclose(ref.zmp[i], [x, 0.0], atol=1e-12)
        np.testing.assert_allclose(ref.hip[i], [x + p.Dcp, 0.0, p.Hc], atol=1e-9)
        if p.hip_mode == 0:    # the cart-table hip starts and ends on the reference, not at rest
            np.testing.assert_allclose(ref.hip_vel[i], 0.0, atol=1e-9)
        np.testing.assert_allclose(ref.hip_acc[i], 0.0, atol=1e-9)
    assert ref.phase[0] == gait.PHASE_START and ref.phase[-1] == gait.PHASE_END
    # first and last swing move the foot by Lp/2, the others by Lp
    moves = [gait.swing_ends(p, j)[1] - gait.swing_ends(p, j)[0] for j in range(p.k)]
    assert moves == [p.Lp / 2] + [p.Lp] * (p.k - 2) + [p.Lp / 2]


def test_common_time_grid():
    for p in (DEF, SPEC):
        ref = gait.reference(p)
        n = p.samples_per_step
        assert len(ref) == round(0.3 * n) + 6 * n + 1            # start phase Tsd, 6 steps, the end
        np.testing.assert_allclose(np.diff(ref.t), 1.0 / n)
    ref = gait.reference(DEF)
    assert ref.q_right.shape == (len(ref), 5) and ref.hip.shape == (len(ref), 3)


def test_q5():
    u = np.linspace(0, 1, 11)
    q, d1, d2 = gait.q5(u)
    assert q[0] == 0 and q[-1] == 1 and q[5] == pytest.approx(0.5)
    assert d1[0] == d1[-1] == 0 and d2[0] == d2[-1] == 0
    assert d1[5] == pytest.approx(1.875)


def test_human_data_and_loader():
    h = human.HUMAN
    assert len(h.percent) == 51 and h.percent[-1] == 100
    assert any("Schwartz" in l for l in h.provenance)
    assert h.mean_deg[0] == pytest.approx([-1.576, 35.8264, 5.5537, -2.0993])
    # interpolation hits the published points and the midpoints linearly
    np.testing.assert_allclose(human.human_angles(0.02), h.mean_deg[1])
    np.testing.assert_allclose(human.human_angles(0.03), (h.mean_deg[1] + h.mean_deg[2]) / 2)
    np.testing.assert_allclose(human.human_angles(0.99), (h.mean_deg[49] + h.mean_deg[0]) / 2)


def test_joint_map_signs_and_mirror():
    hd = np.array([2.0, 20.0, 30.0, 5.0])
    qr = human.map_joints(hd, DEF, model.RIGHT)
    ql = human.map_joints(hd, DEF, model.LEFT)
    np.testing.assert_allclose(ql, -qr)
    # identity map: +adduction = +q1, +flexion = +q2, knee flexion = -q3, +dorsiflexion = +q4
    ident = DEF.replace(**{f: (1.0 if "scale" in f else 0.0) for f in human_pose.MAP_FIELDS})
    np.testing.assert_allclose(np.degrees(human.map_joints(hd, ident, model.RIGHT)), [2, 20, -30, 5, 0])


def test_default_map_gives_a_sensible_pose():
    ref = gait.reference(SPEC)
    b = human_pose.baseline(ref)
    for side, q in ((0, ref.q_right), (1, ref.q_left)):
        qd = np.degrees(q if side == 0 else -q)
        assert np.all(qd <= ROBOT.joint_max_deg + 1e-9) and np.all(qd >= ROBOT.joint_min_deg - 1e-9)
        assert np.all(qd[:, 2] < -40)                      # knees bent (the hip is 10 mm below straight)
        # soles within 10 deg of flat, near the floor and the reference feet in x (within a few mm); sideways the affine
        # map cannot follow the hip sway (docs/gait.md): up to ~3 cm, the optimizer's job
        err = np.abs(b.sole[:, side] - ref.foot[:, side])
        assert err[:, 2].mean() < 5.0 and err[:, 2].max() < 20.0
        assert err[:, 0].mean() < 8.0 and err[:, 1].max() < 32.0
        assert np.abs(qd[:, 1] + qd[:, 2] + qd[:, 3]).max() < 10.0   # sole pitch


def test_default_map_is_the_fitted_optimum():
    # the documented least-squares choice: no single coefficient step improves the residual
    r0 = np.sum(human_pose.map_residuals(SPEC) ** 2)
    for f in ("map_offset_q2", "map_offset_q3", "map_scale_q2"):
        for dv in (-0.05, 0.05):
            p = SPEC.replace(**{f: getattr(SPEC, f) + dv})
            assert np.sum(human_pose.map_residuals(p) ** 2) >= r0 * (1 - 1e-6)


def test_baseline_figures():
    b = human_pose.baseline(gait.reference(SPEC))
    # docs/gait.md records these (the spec's hip); the optimizer must beat them
    assert b.mean_mm == pytest.approx(20.5, abs=0.3)
    assert b.max_mm == pytest.approx(51.4, abs=0.5)
    assert b.inside_share == pytest.approx(0.772, abs=0.01)


def test_convex_hull():
    sq = polygon.convex_hull([(0, 0), (2, 0), (2, 2), (0, 2), (1, 1), (0, 1)])
    np.testing.assert_array_equal(sq, [[0, 0], [2, 0], [2, 2], [0, 2]])
    assert polygon.inside_polygon([1, 1], sq) and not polygon.inside_polygon([3, 1], sq)


# ---------------------------------------------------------------- the cart-table hip (hip_mode 1)
CART = gait_vectors.vector_params()["CART"]
CART2 = gait_vectors.vector_params()["CART2"]


@pytest.mark.parametrize("p", [CART, CART2], ids=["cart", "cart2"])
def test_cart_table_hip_zmp_is_the_reference(p):
    # the cart-table ZMP of the hip reference (CoM = hip - (Dcp, 0) at the height Zc, its
    # acceleration the reference's) is the ZMP reference at every sample
    ref = gait.reference(p)
    assert p.hip_mode == 1
    for i in range(len(ref)):
        com = [ref.hip[i, 0] - p.Dcp, ref.hip[i, 1], p.Zc]
        acc = [ref.hip_acc[i, 0], ref.hip_acc[i, 1], 0.0]
        np.testing.assert_allclose(model.zmp_cart_table(com, acc, ROBOT.g_mm_s2), ref.zmp[i], atol=1e-9)


def _kernel_at(p, zmp, centre):
    """conv[centre]: the normalized kernel r^|k|, k = -K..K, over the clamped ZMP reference."""
    r, k = gait.cart_table_kernel(p)
    w = r ** np.abs(np.arange(-k, k + 1))
    idx = np.clip(centre + np.arange(-k, k + 1), 0, len(zmp) - 1)
    return (w[:, None] * zmp[idx]).sum(axis=0) / w.sum()


@pytest.mark.parametrize("p", [CART, CART2], ids=["cart", "cart2"])
def test_cart_table_hip_derivatives_are_the_differences(p):
    ref = gait.reference(p)
    dt = gait.sample_period(p)
    h = ref.hip[:, :2]
    # acceleration = second difference / dt^2 (the discrete cart-table model c - a d2c = zmp,
    # a = Zc / (g dt^2)), up to the kernel's truncation: the untruncated kernel and the r^n terms
    # satisfy the model exactly; the truncated one (u_k = r^|k| / S, |k| <= K) leaves the residual
    #   R[n] = (a / S) (r^(K+1) (dz[n-K] + dz[n+K]) - r^K (dz[n-K-1] + dz[n+K+1])),
    # dz[m] = zmp[clamp(m)] - zmp[n], so d2c / dt^2 = acc - R g / Zc exactly
    r, k = gait.cart_table_kernel(p)
    a = p.Zc / (ROBOT.g_mm_s2 * dt * dt)
    big_s = (r ** np.abs(np.arange(-k, k + 1))).sum()
    n = np.arange(1, len(ref) - 1)

    def dz(off):
        return ref.zmp[np.clip(n + off, 0, len(ref) - 1)] - ref.zmp[n]

    resid = (a / big_s) * (r ** (k + 1) * (dz(-k) + dz(k)) - r ** k * (dz(-k - 1) + dz(k + 1)))
    d2 = (h[2:] - 2 * h[1:-1] + h[:-2]) / dt ** 2
    np.testing.assert_allclose(d2, ref.hip_acc[1:-1, :2] - resid * ROBOT.g_mm_s2 / p.Zc, atol=1e-6)
    # the truncation is small: |R| g / Zc <= 2 r^K (1 + r) max|dz| / (S dt^2), here < 0.25 mm/s^2
    # on accelerations of ~800 mm/s^2
    assert np.abs(resid * ROBOT.g_mm_s2 / p.Zc).max() < 0.25
    assert np.abs(ref.hip_acc[:, 1]).max() > 500
    # velocity = central difference, one-sided at the two ends
    np.testing.assert_allclose((h[2:] - h[:-2]) / (2 * dt), ref.hip_vel[1:-1, :2], atol=1e-9)
    np.testing.assert_allclose((h[1] - h[0]) / dt, ref.hip_vel[0, :2], atol=1e-9)
    np.testing.assert_allclose((h[-1] - h[-2]) / dt, ref.hip_vel[-1, :2], atol=1e-9)


@pytest.mark.parametrize("p", [CART, CART2], ids=["cart", "cart2"])
def test_cart_table_hip_starts_and_ends_on_the_reference(p):
    ref = gait.reference(p)
    for i in (0, -1):
        np.testing.assert_allclose([ref.hip[i, 0] - p.Dcp, ref.hip[i, 1]], ref.zmp[i], atol=1e-9)
        np.testing.assert_allclose(ref.hip_acc[i, :2], 0.0, atol=1e-6)
    np.testing.assert_allclose(ref.zmp[0], [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(ref.zmp[-1], [(p.k - 1) * p.Lp / 2, 0.0], atol=1e-12)


@pytest.mark.parametrize("p", [CART, CART2], ids=["cart", "cart2"])
def test_cart_table_hip_is_continuous(p):
    # c = (normalized positive kernel) * zmp + A0 r^n + AL r^(L-n), A0 = zmp[0] - conv[0],
    # AL = zmp[L] - conv[L]: a convex combination of ZMP values steps at most as far as the ZMP
    # reference does between two samples, and r^n changes by r^n (1 - r) <= 1 - r per sample, so
    # per axis |c[n+1] - c[n]| <= max |zmp[m+1] - zmp[m]| + (1 - r) (|A0| + |AL|)
    ref = gait.reference(p)
    r, _ = gait.cart_table_kernel(p)
    c = ref.hip[:, :2] - [p.Dcp, 0.0]
    a0 = np.abs(ref.zmp[0] - _kernel_at(p, ref.zmp, 0))
    al = np.abs(ref.zmp[-1] - _kernel_at(p, ref.zmp, len(ref) - 1))
    bound = np.abs(np.diff(ref.zmp, axis=0)).max(axis=0) + (1 - r) * (a0 + al)
    step = np.abs(np.diff(c, axis=0)).max(axis=0)
    assert np.all(step <= bound + 1e-12)
    # and it is a bound that catches a jump: close to the ZMP reference's own largest step (the
    # boundary terms add < 1.5 mm here), broken by a jump of twice its size
    step_zmp = np.abs(np.diff(ref.zmp, axis=0)).max(axis=0)
    assert np.all(bound <= 1.5 * step_zmp + 1.0)
    for axis in (0, 1):
        jumped = c.copy()
        jumped[len(c) // 2:, axis] += 2 * bound[axis]
        assert np.abs(np.diff(jumped, axis=0)).max(axis=0)[axis] > bound[axis]


def test_cart_table_hip_changes_only_hip_x_y():
    cart = gait.reference(CART)
    spec = gait.reference(CART.replace(hip_mode=0))
    np.testing.assert_array_equal(cart.hip[:, 2], spec.hip[:, 2])
    np.testing.assert_array_equal(cart.hip_vel[:, 2], spec.hip_vel[:, 2])
    np.testing.assert_array_equal(cart.hip_acc[:, 2], spec.hip_acc[:, 2])
    for f in ("t", "step", "phase", "support", "foot", "phase_human", "q_right", "q_left"):
        np.testing.assert_array_equal(getattr(cart, f), getattr(spec, f))
    # the ZMP reference differs only by the rest shifts: over the start phase and the last double
    # support (docs/gait.md "Start and stop at rest")
    s0 = gait.start_samples(CART)
    inner = slice(s0 + 1, len(cart) - 1 - s0)
    np.testing.assert_array_equal(cart.zmp[inner], spec.zmp[inner])
    assert np.abs(cart.zmp[:s0] - spec.zmp[:s0]).max() > 5.0
    assert np.abs(cart.zmp[-s0:] - spec.zmp[-s0:]).max() > 5.0
    assert np.abs(cart.hip[:, :2] - spec.hip[:, :2]).max() > 1.0
    # instant() (exact at any t) keeps the spec's hip: the cart-table hip exists on the grid only
    for n in (0, 40, 333, len(cart) - 1):
        np.testing.assert_allclose(gait.instant(CART, cart.t[n]).hip, spec.hip[n], atol=1e-9)


@pytest.mark.parametrize("p", [SPEC, OTHER], ids=["spec", "other"])
def test_hip_mode_0_is_the_spec_hip(p):
    assert p.hip_mode == 0
    ref = gait.reference(p)
    for n in range(0, len(ref), 7):
        m = gait.instant_at(p, *gait.locate_sample(p, n))
        np.testing.assert_array_equal(ref.hip[n], m.hip)
        np.testing.assert_array_equal(ref.hip_vel[n], m.hip_vel)
        np.testing.assert_array_equal(ref.hip_acc[n], m.hip_acc)


def test_cart_table_kernel():
    # r is the root below 1 of a r^2 - (1 + 2a) r + a = 0, a = Zc / (g dt^2); K counts r^k >= 2^-16
    for t_s, n_s, zc in gait_vectors.CT_KERNEL_CASES:
        p = DEF.replace(T=t_s, samples_per_step=n_s, Zc=zc)
        r, k = gait.cart_table_kernel(p)
        a = zc / (ROBOT.g_mm_s2 * (t_s / n_s) ** 2)
        assert 0 < r < 1 and a * r * r - (1 + 2 * a) * r + a == pytest.approx(0.0, abs=1e-12 * (1 + a))
        assert k == min(gait.CT_K_MAX, math.floor(math.log(gait.CT_W_MIN) / math.log(r) + 1e-9))
    assert gait.cart_table_kernel(SPEC) == (pytest.approx(0.85764, abs=1e-5), 72)   # dt 20 ms, Zc 166 mm


def test_cart_table_baseline_figures():
    # docs/gait.md records these: the reference is ZMP-consistent for the hip, what remains is the
    # CoM-vs-hip residual of the unoptimized pose (mostly the x offset Dcp + the pose's CoM offset)
    b = human_pose.baseline(gait.reference(DEF.replace(hip_mode=1)))
    assert b.mean_mm == pytest.approx(9.76, abs=0.1) and b.inside_share == 1.0
    b = human_pose.baseline(gait.reference(DEF.replace(hip_mode=1, Dcp=1.4)))
    assert b.mean_mm == pytest.approx(2.61, abs=0.1) and b.max_mm == pytest.approx(4.74, abs=0.1)


@pytest.mark.parametrize("p", [DEF, CART, CART2], ids=["default", "cart", "cart2"])
def test_cart_table_hip_starts_and_ends_at_rest(p):
    # without the rest shifts the default hip left standing at -106 mm/s sideways; with them the
    # hip's velocity and acceleration at both ends are ~0 and the hip stands on the ZMP reference
    ref = gait.reference(p)
    assert p.hip_mode == 1
    for i in (0, -1):
        assert np.abs(ref.hip_vel[i, :2]).max() < 0.05          # mm/s (one-sided difference)
        assert np.abs(ref.hip_acc[i, :2]).max() < 1e-6
        # one sample in, the hip has moved < 10 um: at rest, not coasting
        assert np.abs(ref.hip[i + (1 if i == 0 else -1), :2] - ref.hip[i, :2]).max() < 0.01
    # the unshifted straight ramp would not start at rest (the figure docs/gait.md gives)
    plain = np.array([gait.instant_at(p, *gait.locate_sample(p, n)).zmp for n in range(len(ref))])
    _, v, _ = gait.cart_table_hip(p, plain)
    assert abs(v[0, 1]) > 50.0 and abs(v[-1, 1]) > 50.0
    # the rest shift of the shifted reference is zero (the weighted future equals the end value)
    a_s, a_e = gait.rest_shift(p, ref.zmp)
    assert np.abs(a_s).max() < 1e-6 and np.abs(a_e).max() < 1e-6


def test_rest_shift_figures():
    # the default walk: the ZMP reference first moves 10.4 mm towards the swing (left) foot, then
    # to the right footprint; at the end the mirror image; both inside the double-support polygon
    ref = gait.reference(DEF)
    s0 = gait.start_samples(DEF)
    a_s, a_e = gait.rest_shift(DEF, np.array([gait.instant_at(DEF, *gait.locate_sample(DEF, n)).zmp
                                              for n in range(len(ref))]))
    assert a_s[1] == pytest.approx(25.0, abs=0.05) and a_e[1] == pytest.approx(-25.0, abs=0.05)
    assert abs(a_s[0]) < 0.05 and abs(a_e[0]) < 0.05
    assert ref.zmp[:s0 + 1, 1].max() == pytest.approx(10.44, abs=0.05)
    for i in list(range(s0 + 1)) + list(range(len(ref) - 1 - s0, len(ref))):
        assert polygon.inside_polygon(ref.zmp[i], ref.poly[i], margin=20.0)


@pytest.mark.parametrize("zy, zx", [(10.0, 20.0), (20.0, 40.0)])
def test_zmp_under_the_sole(zy, zx):
    # docs/gait.md "ZMP under the sole": in single support the ZMP reference lies Zy from the
    # footprint towards the walking line and moves along x from Zx behind to Zx ahead of it, in a
    # straight line; the double support joins the two points; the start and the end stay centred
    p = DEF.replace(Zy=zy, Zx=zx)
    ref, base = gait.reference(p), gait.reference(DEF)
    nss = p.samples_per_step - gait.start_samples(p)
    for j in range(p.k):
        idx = np.nonzero((ref.step == j) & (ref.phase == gait.PHASE_SINGLE))[0]
        assert len(idx) == nss
        f = gait.footprint(p, j)
        u = np.arange(nss) / nss
        inward = 1.0 if f[1] < 0 else -1.0
        if 0 < j < p.k - 1:      # the first and last single supports carry the rest shifts' tails
            np.testing.assert_allclose(ref.zmp[idx, 0], f[0] - zx + 2.0 * zx * u, atol=1e-9)
            np.testing.assert_allclose(ref.zmp[idx, 1], f[1] + inward * zy, atol=1e-9)
            # the default (Zy = Zx = 0) holds the footprint
            np.testing.assert_allclose(base.zmp[idx], np.broadcast_to(f[:2], (nss, 2)), atol=1e-9)
    # within the ranges at least 10 mm inside the support polygon on every sample (continuity:
    # test_continuity_at_every_piece_and_step_boundary on OTHER, Zy 6, Zx 10)
    assert all(polygon.inside_polygon(ref.zmp[i], ref.poly[i], margin=10.0) for i in range(len(ref)))
    np.testing.assert_allclose(ref.zmp[[0, -1]], base.zmp[[0, -1]], atol=1e-12)
    # only the ZMP reference and the hip x, y of the cart-table hip change
    np.testing.assert_array_equal(ref.foot, base.foot)
    np.testing.assert_array_equal(ref.hip[:, 2], base.hip[:, 2])
    assert np.abs(ref.hip[:, 1]).max() < np.abs(base.hip[:, 1]).max() - 0.5 * zy
