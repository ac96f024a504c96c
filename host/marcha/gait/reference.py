"""Double-precision reference of the gait reference generator (spec section 2).

Everything the optimizer starts from, on one common time grid: hip position, velocity and
acceleration, both feet, the ZMP reference, the support polygon of each instant and the human
joint references mapped to robot joint angles. ``lib/gait`` is the fixed-point C version, checked
against this module through ``test/vectors/gait_vectors.h``. The human data and the joint map are
marcha.gait.human's, the polygons' geometry marcha.gait.polygon's, the unoptimized pose (the
baseline) and the joint map's fit marcha.gait.human_pose's.

Units: mm, s, mm/s, mm/s^2, radians (joint angles), degrees only for the human data.

Time line of a walk of ``k`` steps (see docs/gait.md):

- a standing start phase of length ``Tsd``: both feet side by side on ``x = 0``, the hip still at
  ``(Dcp, 0, Hc)``, the ZMP reference moving in a straight line from the centre between the feet
  to the first support footprint (spec 2, start/stop extension);
- steps ``j = 0..k-1`` of length ``T``: single support (``Tss``) then double support (``Tsd``).
  Step ``j`` is supported by the right foot when ``j`` is even. Footprints advance ``Lp/2`` per
  step; the first and the last swing move the foot by ``Lp/2`` only, so the walk starts and ends
  with the feet side by side and the hip/ZMP centred between them;
- samples ``n = 0..S0 + k*N`` at ``t = n*T/N`` (``S0 = Tsd*N/T`` start samples, ``N`` samples per
  step); the last sample is the final standing instant.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marcha.model import kinematics as model
from marcha.gait import footsteps
from marcha.gait.footsteps import Footsteps
from marcha.gait.human import human_angles, map_joints
from marcha.gait.params import GaitParams
from marcha.gait.polygon import convex_hull, sole_rectangle
from marcha.model.robot import ROBOT, Robot

PHASE_START, PHASE_SINGLE, PHASE_DOUBLE, PHASE_END = 0, 1, 2, 3
SUPPORT_RIGHT, SUPPORT_LEFT, SUPPORT_BOTH = 1, 2, 3
POLY_MAX = 8


# ---------------------------------------------------------------- polynomials
def q5(u):
    """Q5(u) = 10u^3 - 15u^4 + 6u^5 and its first and second derivatives in u."""
    u = np.asarray(u, dtype=float)
    return (u ** 3 * (10.0 - 15.0 * u + 6.0 * u * u), 30.0 * u * u * (1.0 - u) ** 2,
            60.0 * u * (1.0 - u) * (1.0 - 2.0 * u))


def smooth3(s):
    """3s^2 - 2s^3 (the spec's cubic for the swing foot)."""
    return s * s * (3.0 - 2.0 * s)


# ---------------------------------------------------------------- time grid
def sample_period(p: GaitParams) -> float:
    return p.T / p.samples_per_step


def start_samples(p: GaitParams) -> int:
    return int(round(p.Tsd * p.samples_per_step / p.T))


def sample_count(p: GaitParams) -> int:
    return start_samples(p) + p.k * p.samples_per_step + 1


def sample_times(p: GaitParams) -> np.ndarray:
    return np.arange(sample_count(p)) * sample_period(p)


def right_heel_strike(p: GaitParams) -> float:
    """Walk time of a right heel strike: the right foot lands at Tss of step 1."""
    return p.Tsd + p.T + p.Tss


def joint_phases(p: GaitParams, t):
    """Human gait phase in [0, 1) of the right and the left leg at walk time(s) t."""
    pr = np.mod((np.asarray(t, dtype=float) - right_heel_strike(p)) / (2.0 * p.T), 1.0)
    return pr, np.mod(pr + p.phase_shift / 100.0, 1.0)


# ---------------------------------------------------------------- one instant
@dataclass
class Instant:
    step: int
    phase: int
    support: int
    hip: np.ndarray
    hip_vel: np.ndarray
    hip_acc: np.ndarray
    foot: np.ndarray        # (2, 3) by model.RIGHT / model.LEFT
    zmp: np.ndarray         # (2,)
    poly: np.ndarray        # (m, 2) counter-clockwise


def footprint(p: GaitParams, j: int, steps: Footsteps | None = None) -> np.ndarray:
    """Support footprint of step j (sole point on the floor): the formula's (j Lp/2, -+Lcp), or the
    footstep sequence's (marcha.gait.footsteps)."""
    if steps is not None:
        return steps.support(j)
    side_y = -p.Lcp if j % 2 == 0 else p.Lcp
    return np.array([j * p.Lp / 2.0, side_y, 0.0])


def sole_zmp(p: GaitParams, j: int, u: float, steps: Footsteps | None = None, foot=None) -> np.ndarray:
    """ZMP reference (x, y) mm of the single support of step j at the fraction u = tau / Tss in [0, 1]:
    the footprint's centre moved Zy towards the walking line and, along x, from Zx behind it (u = 0)
    to Zx ahead of it (u = 1) in a straight line (docs/gait.md "ZMP under the sole"; Zy = Zx = 0:
    the footprint, held). The double support joins this point at u = 1 to the next step's at u = 0.
    foot: the foot's centre when it is not the footprint (the trailing foot of a pivot turn)."""
    f = footprint(p, j, steps) if foot is None else foot
    inward = 1.0 if j % 2 == 0 else -1.0               # the right footprint (y < 0) moves towards +y
    return np.array([f[0] + p.Zx * (2.0 * u - 1.0), f[1] + inward * p.Zy])


def swing_ends(p: GaitParams, j: int) -> tuple[float, float]:
    """x where the swing foot of step j lifts off and lands (the formula's footprints)."""
    return max(j - 1, 0) * p.Lp / 2.0, min(j + 1, p.k - 1) * p.Lp / 2.0


def _locate(p: GaitParams, t: float) -> tuple[int, float]:
    """(step, time in step); step -1 = start phase; clamped to the end of the last step."""
    if t < p.Tsd:
        return -1, max(t, 0.0)
    j = int(math.floor((t - p.Tsd) / p.T))
    if j >= p.k:
        return p.k - 1, p.T
    return j, t - p.Tsd - j * p.T


def locate_sample(p: GaitParams, n: int) -> tuple[int, float, bool]:
    """Sample n -> (step, time in step, single support?), in integers like the C code."""
    s0, N = start_samples(p), p.samples_per_step
    dt = sample_period(p)
    if n < s0:
        return -1, n * dt, False
    j, i = divmod(n - s0, N)
    if j >= p.k:
        j, i = p.k - 1, N
    return j, i * dt, i < N - s0


def instant(p: GaitParams, t: float, robot: Robot = ROBOT) -> Instant:
    """All references at walk time t (s); exact at any t, not only on the grid."""
    j, tau = _locate(p, t)
    return instant_at(p, j, tau, tau < p.Tss, robot)


def instant_at(p: GaitParams, j: int, tau: float, single: bool, robot: Robot = ROBOT,
               steps: Footsteps | None = None, formula: bool | None = None) -> Instant:
    """All references at time tau into step j (j = -1: the start phase); the footprints of steps
    (marcha.gait.footsteps; None: the formula's, from_params; its k must be p.k). formula: steps is
    the formula's (from_params), for the hip's advance computed as the formula does (Lp / 2)."""
    formula = steps is None if formula is None else formula
    st = steps if steps is not None else footsteps.from_params(p)
    if j < 0:
        other, first = st.support(-1), st.support(0)
        feet = np.array([first, other])                 # step 0 stands on the right foot
        centre0 = (first[:2] + other[:2]) / 2.0
        f0 = sole_zmp(p, 0, 0.0, st)
        zmp = centre0 + (f0 - centre0) * (tau / p.Tsd)
        hip = np.array([p.Dcp + centre0[0], centre0[1], p.Hc])
        return Instant(-1, PHASE_START, SUPPORT_BOTH, hip, np.zeros(3), np.zeros(3), feet, zmp,
                       support_polygon(feet, SUPPORT_BOTH, robot))
    sup_side = model.RIGHT if j % 2 == 0 else model.LEFT
    sw_side = 1 - sup_side
    sgn = -1.0 if sup_side == model.RIGHT else 1.0      # towards the support foot
    last = j >= p.k - 1
    fs, fn = st.support(j), st.support(j + 1)           # the support footprint, the next (the landing)

    # hip x: one Q5 over the step (the last step stands still: the feet end side by side)
    dx = 0.0 if last else (p.Lp / 2.0 if formula else fn[0] - fs[0])   # the formula's advance, as it was
    u = tau / p.T
    a0, a1, a2 = q5(u)
    hx, vx, ax = p.Dcp + fs[0] + dx * a0, dx * a1 / p.T, dx * a2 / p.T ** 2
    # hip y and z: Q5 up over the first half, down over the second, about the walking line, which
    # moves from the middle of the feet at the step's start to that at its end (0 for the formula)
    half = p.T / 2.0
    if tau <= half:
        b0, b1, b2 = q5(tau / half)
        ud = 1.0
    else:
        b0, b1, b2 = q5((tau - half) / half)
        b0, ud = 1.0 - b0, -1.0
    m0 = (st.support(j - 1)[1] + fs[1]) / 2.0
    dm = (fs[1] + fn[1]) / 2.0 - m0
    hy, vy, ay = sgn * p.Fc * b0, ud * sgn * p.Fc * b1 / half, ud * sgn * p.Fc * b2 / half ** 2
    if m0 != 0.0 or dm != 0.0:                          # footprints off the formula's walking line y = 0
        hy, vy, ay = hy + m0 + dm * a0, vy + dm * a1 / p.T, ay + dm * a2 / p.T ** 2
    hz, vz, az = p.Hc + p.Ec * b0, ud * p.Ec * b1 / half, ud * p.Ec * b2 / half ** 2

    feet = np.zeros((2, 3))
    feet[sup_side] = fs
    fa = st.liftoff(j - 1)                              # where the swing foot lifts off
    ys = -sgn                                          # the swing foot's side: +1 left, -1 right
    if single:
        s = min(tau / p.Tss, 1.0)
        bump = smooth3(2.0 * s) if s <= 0.5 else smooth3(2.0 - 2.0 * s)
        c = smooth3(s)
        feet[sw_side] = [fa[0] + (fn[0] - fa[0]) * c, fa[1] + (fn[1] - fa[1]) * c + ys * (p.Fp - p.Lcp) * bump,
                         p.Ep * bump]
        phase, support = PHASE_SINGLE, (SUPPORT_RIGHT if sup_side == model.RIGHT else SUPPORT_LEFT)
        zmp = sole_zmp(p, j, tau / p.Tss, st)
    else:
        w = (tau - p.Tss) / p.Tsd
        trail = fs if last or st.turn[j] == 0.0 else footsteps.pivot(fs, fn, st.turn[j], w)
        feet[sup_side] = trail
        feet[sw_side] = fn
        phase, support = PHASE_DOUBLE, SUPPORT_BOTH
        a = sole_zmp(p, j, 1.0, st, trail)
        nxt = sole_zmp(p, j + 1, 0.0, st) if not last else (fs[:2] + fn[:2]) / 2.0
        zmp = a + (nxt - a) * w
    return Instant(j, phase, support, np.array([hx, hy, hz]), np.array([vx, vy, vz]), np.array([ax, ay, az]),
                   feet, zmp, support_polygon(feet, support, robot))


# ---------------------------------------------------------------- support polygon
def support_polygon(feet: np.ndarray, support: int, robot: Robot = ROBOT) -> np.ndarray:
    """The sole rectangle of the support foot, or the convex hull of both in double support."""
    if support == SUPPORT_RIGHT:
        return convex_hull(sole_rectangle(feet[model.RIGHT], robot))
    if support == SUPPORT_LEFT:
        return convex_hull(sole_rectangle(feet[model.LEFT], robot))
    return convex_hull(np.vstack([sole_rectangle(feet[0], robot), sole_rectangle(feet[1], robot)]))



# ---------------------------------------------------------------- the whole walk
@dataclass
class GaitRef:
    """The references of a whole walk, one row per sample of the common grid."""
    params: GaitParams
    t: np.ndarray           # (n,) s
    step: np.ndarray        # (n,) -1 = start phase
    phase: np.ndarray       # (n,) PHASE_*
    support: np.ndarray     # (n,) SUPPORT_*
    hip: np.ndarray         # (n, 3) mm
    hip_vel: np.ndarray     # (n, 3) mm/s
    hip_acc: np.ndarray     # (n, 3) mm/s^2
    foot: np.ndarray        # (n, 2, 3) mm, [:, model.RIGHT], [:, model.LEFT]
    zmp: np.ndarray         # (n, 2) mm
    poly: list              # n arrays (m, 2), CCW, mm
    phase_human: np.ndarray  # (n, 2) human gait phase of the right / left leg
    q_right: np.ndarray     # (n, 5) rad
    q_left: np.ndarray      # (n, 5) rad

    def __len__(self) -> int:
        return len(self.t)


# ---------------------------------------------------------------- the cart-table hip (hip_mode 1)
CT_W_MIN = 2.0 ** -16     # kernel weights below this (relative to the centre) are dropped
CT_K_MAX = 512            # and the kernel never reaches further (lib/gait: GAIT_CT_K_MAX)


def cart_table_kernel(p: GaitParams, robot: Robot = ROBOT) -> tuple[float, int]:
    """Decay r and half-width K of the cart-table kernel on the sample grid.

    The discrete cart-table model ``c[n] - a (c[n+1] - 2 c[n] + c[n-1]) = zmp[n]`` with
    ``a = Zc / (g dt^2)`` (the second difference standing for the acceleration) has the bounded
    Green's function ``r^|k|``, ``r`` the root below 1 of ``a r^2 - (1 + 2a) r + a = 0``:
    ``r = 1 + b/2 - sqrt(b + b^2/4)`` with ``b = 1/a``."""
    dt = sample_period(p)
    b = robot.g_mm_s2 * dt * dt / p.Zc
    r = 1.0 + b / 2.0 - math.sqrt(b + b * b / 4.0)
    k, w = 0, 1.0
    while k < CT_K_MAX and w * r >= CT_W_MIN:
        w *= r
        k += 1
    return r, k


def cart_table_hip(p: GaitParams, zmp: np.ndarray, robot: Robot = ROBOT):
    """Hip x, y (n, 2) mm, their velocity and acceleration whose cart-table ZMP (CoM = hip, height
    Zc) is the ZMP reference ``zmp`` (n, 2) on every sample, starting and ending on it.

    c = the ZMP reference convolved with the normalized kernel r^|k| (held constant beyond the
    walk's ends), plus the homogeneous terms (p0 - c0) r^n and (pN - cN) r^(N-n) that put the walk's
    first and last samples on the reference (the robot stands there). Both parts satisfy the
    discrete model, so acc = (c - zmp) g / Zc is the second difference of c / dt^2 up to the
    kernel's truncation (weights below CT_W_MIN dropped: < 0.25 mm/s^2 on the vector walks; the
    exact residual is in host/tests/test_gait.py). Velocity: central difference (one-sided at the
    ends). lib/gait computes the same per sample (gait_sample_at, docs/gait.md)."""
    r, k = cart_table_kernel(p, robot)
    n = len(zmp)
    w = r ** np.abs(np.arange(-k, k + 1))
    w /= w.sum()
    idx = np.clip(np.arange(n)[:, None] + np.arange(-k, k + 1)[None, :], 0, n - 1)
    conv = np.einsum("nk,nkc->nc", np.broadcast_to(w, idx.shape), zmp[idx])
    m = np.arange(n)[:, None]
    c = conv + (zmp[0] - conv[0]) * r ** m + (zmp[-1] - conv[-1]) * r ** (n - 1 - m)
    dt = sample_period(p)
    acc = (c - zmp) * robot.g_mm_s2 / p.Zc
    vel = np.zeros_like(c)
    vel[1:-1] = (c[2:] - c[:-2]) / (2.0 * dt)
    vel[0], vel[-1] = (c[1] - c[0]) / dt, (c[-1] - c[-2]) / dt
    return c, vel, acc


def rest_bump(p: GaitParams) -> np.ndarray:
    """The shape of the rest shift over the start phase, samples i = 0..S0: 4 u (1 - u), u = i/S0
    (0 at both ends: the ZMP reference stays continuous; the end phase uses it reversed)."""
    s0 = start_samples(p)
    i = np.arange(s0 + 1, dtype=float)
    return 4.0 * i * (s0 - i) / float(s0 * s0)


def rest_shift(p: GaitParams, zmp: np.ndarray, robot: Robot = ROBOT) -> tuple[np.ndarray, np.ndarray]:
    """Amplitudes (x, y mm) of the start and the end shift that make the cart-table hip start and end
    at rest (docs/gait.md "Start and stop at rest").

    The cart-table hip of a ZMP reference p is at rest at sample 0 (c[-1] = c[0] = c[1] = p[0]) when
    the kernel-weighted future of p equals p[0]: ``S = sum_{d=1..K} r^d (p[d] - p[0]) = 0``. The
    straight start ramp to the first support footprint gives S != 0 (the hip would start at
    -106 mm/s), so the start phase adds ``alpha * bump(i)`` with ``alpha = -S / sum_{d=1..S0} r^d
    bump(d)``: the ZMP first moves towards the swing foot, inside the double-support polygon. The
    last double support gets the same at the walk's end (sums backwards from the last sample, the
    ZMP held beyond it). S is taken on the reference without the shifts (the two ends do not see
    each other within K samples on the walks the parameters allow but the shortest; the cart-table
    hip's boundary terms absorb what they do see)."""
    r, k = cart_table_kernel(p, robot)
    n, s0 = len(zmp), start_samples(p)
    if s0 < 2:                                  # no bump fits a phase of one sample
        return np.zeros(2), np.zeros(2)
    w = r ** np.arange(1, k + 1)
    d = np.arange(1, k + 1)
    fwd = zmp[np.clip(d, 0, n - 1)] - zmp[0]
    bwd = zmp[np.clip(n - 1 - d, 0, n - 1)] - zmp[-1]
    phi = (r ** np.arange(1, s0 + 1) * rest_bump(p)[1:]).sum()
    return -(w[:, None] * fwd).sum(0) / phi, -(w[:, None] * bwd).sum(0) / phi


def rest_plan(p: GaitParams, zmp: np.ndarray, robot: Robot = ROBOT) -> np.ndarray:
    """The ZMP reference with the rest shifts (rest_shift) added over the start phase and over the
    last double support: the ZMP reference of hip_mode 1."""
    a_s, a_e = rest_shift(p, zmp, robot)
    bump = rest_bump(p)
    s0 = len(bump) - 1
    out = np.array(zmp, dtype=float)
    out[:s0 + 1] += a_s[None, :] * bump[:, None]
    out[len(out) - 1 - s0:] += a_e[None, :] * bump[::-1, None]
    return out


def reference(p: GaitParams, robot: Robot = ROBOT, rest: bool = True, steps: Footsteps | None = None) -> GaitRef:
    """The references of the walk on its grid. rest=False drops the rest shifts of hip_mode 1 (the
    straight ZMP ramps, the hip leaving standing at speed): for the before/after figures only, the
    C (lib/gait) always has them. steps: the footprints (marcha.gait.footsteps; None: the formula's);
    their number of steps replaces p.k."""
    if steps is not None:
        p = p.replace(k=steps.check().k)
    st = steps if steps is not None else footsteps.from_params(p)
    t = sample_times(p)
    inst = [instant_at(p, *locate_sample(p, n), robot, st, steps is None) for n in range(len(t))]
    # the last sample ends standing: feet side by side, double support
    last = inst[-1]
    last.phase = PHASE_END
    if p.hip_mode == 1:    # the cart-table hip replaces the spec's hip x, y (z stays)
        plan = np.array([i.zmp for i in inst])
        plan = rest_plan(p, plan, robot) if rest else plan
        c, v, a = cart_table_hip(p, plan, robot)
        for i, row in enumerate(inst):
            row.zmp = plan[i]
            row.hip = np.array([c[i, 0] + p.Dcp, c[i, 1], row.hip[2]])
            row.hip_vel = np.array([v[i, 0], v[i, 1], row.hip_vel[2]])
            row.hip_acc = np.array([a[i, 0], a[i, 1], row.hip_acc[2]])
    pr, pl = joint_phases(p, t)
    return GaitRef(
        params=p, t=t,
        step=np.array([i.step for i in inst]), phase=np.array([i.phase for i in inst]),
        support=np.array([i.support for i in inst]),
        hip=np.array([i.hip for i in inst]), hip_vel=np.array([i.hip_vel for i in inst]),
        hip_acc=np.array([i.hip_acc for i in inst]), foot=np.array([i.foot for i in inst]),
        zmp=np.array([i.zmp for i in inst]), poly=[i.poly for i in inst],
        phase_human=np.stack([pr, pl], axis=1),
        q_right=map_joints(human_angles(pr), p, model.RIGHT),
        q_left=map_joints(human_angles(pl), p, model.LEFT))
