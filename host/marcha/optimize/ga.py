"""Per-instant genetic algorithm of spec section 3: the double-precision twin of
``lib/gait_optimizer`` (see docs/optimizer.md).

The GA's decisions are integer and identical to the C library's: genes are signed bam32
(joints) and um (hip) held in Python ints / int64 arrays, the PRNG is the same xorshift32
(``marcha.optimize.prng``), probabilities and the crossover weight are Q16, and the fitness is an integer
number of um. Only the fitness itself differs: here it is the double-precision model
(``marcha.model.kinematics``, vectorized over a population below) floored to um, in C the fixed-point
``model_pose``. With a fitness that both languages compute exactly (the tests use a synthetic
one) the two runs are identical bit for bit; with the model fitness they differ only where a
1-2 um difference between the models flips a comparison (bounded in test_gait_optimizer).

Units: user-facing mm and degrees; inside, um and bam32 as in C.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from marcha.model import kinematics as model
from marcha.gait import params
from marcha.optimize.prng import XorShift32, instant_seed
from marcha.model.robot import ROBOT, Robot

GENES = 11
JOINT_GENES = 8
HIP_X, HIP_Y, HIP_Z = 8, 9, 10
POP_MAX = 32
GEN_MAX = 64
MAX_STEP_BAM_MAX = 1 << 29     # 45 deg: the largest joint-rate limit (GA_MAX_STEP_BAM_MAX)
Q16 = 65536
TWO32 = 1 << 32

FLAG_ELITISM = 0x01
FLAG_WARM_START = 0x02
FLAG_NONUNIFORM = 0x04
FLAG_FLAT_ANKLE = 0x08
FLAG_IK = 0x10          # analytic-IK mode: only the hip genes are searched; legs by IK
FLAG_PREDICT = 0x20     # warm genes extrapolated at constant velocity from the last two instants
FLAG_COM = 0x40         # CoM-tracking fitness ([ga] fitness = 1): the CoM's distance to the instant's target


# ---------------------------------------------------------------- unit conversions
def bam_from_rad(rad) -> np.ndarray:
    """Signed bam32 (int64 array) from radians."""
    return np.rint(np.asarray(rad, dtype=float) / (2.0 * math.pi) * TWO32).astype(np.int64)


def rad_from_bam(bam) -> np.ndarray:
    return np.asarray(bam, dtype=float) * (2.0 * math.pi / TWO32)


def bam_from_deg(deg) -> np.ndarray:
    return bam_from_rad(np.radians(deg))


def deg_from_bam(bam) -> np.ndarray:
    return np.degrees(rad_from_bam(bam))


def um_from_mm(mm) -> np.ndarray:
    return np.rint(np.asarray(mm, dtype=float) * 1000.0).astype(np.int64)


def q16(x: float) -> int:
    return int(round(x * Q16))


# ---------------------------------------------------------------- parameters
# The source's algorithm (spec 3) in the [ga] fields: every project improvement off, the bands
# as the params file's first defaults (1 deg and 1 mm per unit of depth), a 5 mm gate.
FAITHFUL = {"ik": 0, "elitism": 0, "warm_start": 0, "predict": 0, "track": 0.0, "flat_ankle": 0,
            "nonuniform": 0, "w_tilt": 0.0, "w_smooth": 0.0, "band_hip": 1.0, "band_hip_z": 1.0,
            "threshold": 5.0, "W": 0.5, "max_step": 0.0, "fitness": 0, "correct": 0, "harmonics": 10}
# The planned-acceleration set: the [ga] defaults before the played-consistent ones (the source's
# fitness on the uncorrected cart-table hip, a warm start, the 1 deg joint-rate limit, the Fourier
# smoothing of 10 harmonics a gait cycle), which
# docs/optimizer.md's defaults table and consistent table compare with
PLANNED = {"fitness": 0, "correct": 0, "warm_start": 1, "max_step": 1.0, "harmonics": 10}


def faithful_params(**kw):
    """params.GaParams of the source's GA (FAITHFUL) plus ``kw``."""
    return params.make("ga", {**FAITHFUL, **kw})


def ga_params(**kw):
    """A validated params.GaParams ([ga] of data/params.toml) from the defaults plus ``kw``."""
    return params.make("ga", kw)


def flags_of(ga) -> int:
    return ((FLAG_ELITISM if ga.elitism else 0) | (FLAG_WARM_START if ga.warm_start else 0)
            | (FLAG_NONUNIFORM if ga.nonuniform else 0) | (FLAG_FLAT_ANKLE if ga.flat_ankle else 0)
            | (FLAG_IK if ga.ik else 0) | (FLAG_PREDICT if ga.predict else 0)
            | (FLAG_COM if ga.fitness == 1 else 0))


def ga_fixed(ga) -> "GaFixed":
    """The C ga_params_t of a params.GaParams, from its C integers (params.toml c_scale) with the
    integer arithmetic of ga_params_from_gait (lib/gait_optimizer/src/ga_params_map.c)."""
    c = ga.c_values()

    def rnd(a: int, b: int) -> int:
        return (a + b // 2) // b
    bj = rnd(c["depth_q16"] * c["band_joint_mdeg"] * 65536, 360000)
    bh = rnd(c["depth_q16"] * c["band_hip_um"], 65536)
    bz = rnd(c["depth_q16"] * c["band_hip_z_um"], 65536)
    return GaFixed(pop=c["pop"], gens=c["gens"], pc_q16=c["pc_q16"], pm_q16=c["pm_q16"],
                   lambda_q16=c["lambda_q16"], conv_q16=c["conv_q16"], nonuniform_b=c["nonuniform_b"],
                   flags=flags_of(ga), w_foot_q16=c["w_q16"],
                   w_tilt_um=rnd(c["w_tilt_um_per_deg"] * 5729578, 100000),   # x 180/pi: per unit sine
                   gate_um=c["threshold_um"], band=(bj,) * JOINT_GENES + (bh, bh, bz),
                   w_smooth_q16=c["w_smooth_q16"], track_um=c["track_um"],
                   max_step_bam=rnd(c["max_step_mdeg"] * (1 << 32), 360000), w_acc_q16=c["w_acc_q16"])


@dataclass(frozen=True)
class GaFixed:
    """The C ga_params_t, field for field (integer units)."""
    pop: int
    gens: int
    pc_q16: int
    pm_q16: int
    lambda_q16: int
    conv_q16: int
    nonuniform_b: int
    flags: int
    w_foot_q16: int
    w_tilt_um: int
    gate_um: int
    band: tuple
    w_smooth_q16: int = 0
    track_um: int = 0
    max_step_bam: int = 0     # joint-rate limit per instant, bam32 (0: off)
    w_acc_q16: int = 0        # CoM-tracking fitness: weight of the deviation's second difference, Q16

    def check(self) -> int:
        """0 when valid, else the 1-based index of the bad field (as ga_params_check)."""
        checks = [2 <= self.pop <= POP_MAX, 1 <= self.gens <= GEN_MAX, 0 <= self.pc_q16 <= Q16,
                  0 <= self.pm_q16 <= Q16, 0 <= self.lambda_q16 <= Q16, 0 <= self.conv_q16 <= Q16,
                  0 <= self.nonuniform_b <= 16, self.flags & ~0x7F == 0,
                  0 <= self.w_foot_q16 <= 64 << 16, 0 <= self.w_tilt_um <= 10_000_000,
                  self.gate_um >= -1, all(b >= 0 for b in self.band), 0 <= self.w_smooth_q16 <= 10 << 16,
                  0 <= self.track_um <= 20000, 0 <= self.max_step_bam <= MAX_STEP_BAM_MAX,
                  0 <= self.w_acc_q16 <= 1000 << 16]
        for i, ok in enumerate(checks):
            if not ok:
                return i + 1
        return 0


# ---------------------------------------------------------------- one instant's reference
@dataclass
class InstantRef:
    """One instant's reference, user units (mm, rad, mm/s^2)."""
    q: np.ndarray              # (2, 4) joint references q1..q4, right then left, rad
    hip: np.ndarray            # (3,) hip reference, mm
    acc: np.ndarray            # (3,) CoM (= hip) acceleration for the cart-table ZMP, mm/s^2
    feet: np.ndarray           # (2, 3) sole point references, mm
    zmp_ref: np.ndarray        # (2,) ZMP reference, mm
    contact: tuple = (True, True)   # feet on the floor (support polygon), right, left
    t: float = 0.0             # time, s
    poly: np.ndarray | None = None  # support polygon (m, 2) CCW, mm; None: from feet and contact
    prev_hip: np.ndarray | None = None  # previous instant's best hip (continuity term), mm
    prev_q_bam: np.ndarray | None = None  # (8,) previous instant's joint genes (rate limit), bam32
    com_target: np.ndarray | None = None  # (3,) CoM-tracking fitness: the instant's target CoM, mm
    prev_dev: np.ndarray | None = None    # (2, 2) CoM-tracking fitness: x, y CoM deviation from the
    #                                       target of the previous two instants (i-1, i-2), mm

    def fixed(self) -> dict:
        return {"q_bam": bam_from_rad(self.q), "hip_um": um_from_mm(self.hip),
                "acc_um_s2": um_from_mm(self.acc), "foot_um": um_from_mm(self.feet),
                "zmp_ref_um": um_from_mm(self.zmp_ref), "prev_q_bam": self.prev_q_bam}


# ---------------------------------------------------------------- population-wide model
def _dh_batch(theta: np.ndarray, l: float, alpha: float) -> np.ndarray:
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    a = np.zeros(theta.shape + (4, 4))
    a[..., 0, 0] = ct
    a[..., 0, 1] = -st * ca
    a[..., 0, 2] = st * sa
    a[..., 0, 3] = l * ct
    a[..., 1, 0] = st
    a[..., 1, 1] = ct * ca
    a[..., 1, 2] = -ct * sa
    a[..., 1, 3] = l * st
    a[..., 2, 1] = sa
    a[..., 2, 2] = ca
    a[..., 3, 3] = 1.0
    return a


def pose_batch(q_right: np.ndarray, q_left: np.ndarray, hip: np.ndarray, robot: Robot = ROBOT):
    """model.sole_point / link_centres / com for P poses at once.

    q_right, q_left: (P, 5) rad; hip (P, 3) mm. Returns soles (P, 2, 3), sole normals (P, 2, 3)
    (= -x axis of frame 9, as robot_model), CoM (P, 3), all mm.
    """
    p = q_right.shape[0]
    masses = model.link_masses(robot)
    com = hip * robot.torso_g + robot.torso_g * robot.torso_offset_mm
    soles = np.empty((p, 2, 3))
    normals = np.empty((p, 2, 3))
    for side, q in ((model.RIGHT, q_right), (model.LEFT, q_left)):
        sign = 1.0 if side == model.RIGHT else -1.0
        f = np.tile(np.eye(4), (p, 1, 1))
        f[:, :3, 3] = hip
        frames = [f]
        for r in robot.rows:
            theta = np.full(p, sign * math.radians(r.theta_deg))
            if r.joint:
                theta = theta + q[:, r.joint - 1]
            f = f @ _dh_batch(theta, r.l_mm, sign * math.radians(r.alpha_deg))
            frames.append(f)
        for k, link in enumerate(robot.links):
            off = link.offset_mm if side == model.RIGHT else model.mirror_y(link.offset_mm)
            fr = frames[link.after_row]
            c = fr[:, :3, :3] @ off + fr[:, :3, 3]
            com = com + link.mass_g * c
        soles[:, side] = frames[-1][:, :3, 3]
        normals[:, side] = -frames[-1][:, :3, 0]
    return soles, normals, com / masses.sum()


def leg_angles(genes: np.ndarray, flags: int) -> tuple[np.ndarray, np.ndarray]:
    """(P, 11) integer genes -> right and left (P, 5) joint angles, rad (as ga_leg_angles)."""
    g = np.asarray(genes, dtype=np.int64).reshape(-1, GENES)
    out = []
    for s in (0, 1):
        q = np.zeros((g.shape[0], 5))
        q[:, :4] = rad_from_bam(g[:, 4 * s:4 * s + 4])
        if flags & (FLAG_FLAT_ANKLE | FLAG_IK):     # IK mode: its joint genes are the IK's q1..q4
            q[:, 4] = -q[:, 0]
        out.append(q)
    return out[0], out[1]


@dataclass
class Terms:
    zmp: np.ndarray        # (P, 2) mm
    zmp_err: np.ndarray    # (P,) mm
    foot_err: np.ndarray   # (P, 2) mm
    tilt_deg: np.ndarray   # (P, 2) deg
    soles: np.ndarray      # (P, 2, 3) mm
    com: np.ndarray | None = None   # (P, 3) mm

    def row(self, i: int) -> "Terms":
        return Terms(self.zmp[i], self.zmp_err[i], self.foot_err[i], self.tilt_deg[i], self.soles[i],
                     None if self.com is None else self.com[i])


def fitness_batch(ref: InstantRef, fp: GaFixed, genes, form: str = "corrected"):
    """Fitness of spec 3 (um, int64, floored) and its terms for each row of genes (P, 11)."""
    g = np.asarray(genes, dtype=np.int64).reshape(-1, GENES)
    hip = g[:, HIP_X:HIP_Z + 1] / 1000.0
    if fp.flags & FLAG_IK:
        qr, ql = ik_legs_limited(hip, ref, fp)
    else:
        qr, ql = leg_angles(g, fp.flags)
    soles, normals, com = pose_batch(qr, ql, hip)
    ax, ay, az = ref.acc
    gz = ROBOT.g_mm_s2
    if form == "corrected":
        zmp = np.stack([com[:, 0] - com[:, 2] * ax / (az + gz), com[:, 1] - com[:, 2] * ay / (az + gz)], 1)
    else:
        zmp = np.stack([com[:, 0] + (com[:, 2] * ax - com[:, 0] * az) / gz,
                        com[:, 1] + (com[:, 2] * ay - com[:, 1] * az) / gz], 1)
    zerr = np.hypot(*(zmp - ref.zmp_ref).T)
    if fp.flags & FLAG_COM:
        # CoM tracking: the CoM's x, y distance to the instant's target, plus w_acc times the second
        # difference of the deviation against the two instants already decided (the ZMP error a
        # deviation makes is the deviation minus Zc/(g dt^2) times its second difference)
        if ref.com_target is None:
            raise ValueError("[ga] fitness = 1 needs each instant's com_target (marcha.optimize.consistent.gait_refs)")
        dev = com[:, :2] - np.asarray(ref.com_target, dtype=float)[None, :2]
        zerr = np.hypot(*dev.T)
        if fp.w_acc_q16 and ref.prev_dev is not None:
            pd = np.asarray(ref.prev_dev, dtype=float)
            zerr = zerr + (fp.w_acc_q16 / Q16) * np.hypot(*(dev - 2.0 * pd[0] + pd[1]).T)
    d = np.linalg.norm(soles - ref.feet[None], axis=2)
    sin_tilt = np.clip(np.hypot(normals[..., 0], normals[..., 1]), 0.0, 1.0)
    f_mm = zerr + (fp.w_foot_q16 / Q16) * d.sum(1) / 2.0 + (fp.w_tilt_um / 1000.0) * sin_tilt.sum(1) / 2.0
    if fp.w_smooth_q16 and ref.prev_hip is not None:
        d2 = ((hip - ref.prev_hip) ** 2).sum(1)          # mm^2: quadratic, so small moves are cheap
        f_mm = f_mm + (fp.w_smooth_q16 / Q16) * d2
    f_um = np.floor(f_mm * 1000.0).astype(np.int64)
    return f_um, Terms(zmp, zerr, d, np.degrees(np.arcsin(sin_tilt)), soles, com)


# ---------------------------------------------------------------- analytic leg IK (flat sole)
@dataclass(frozen=True)
class LegGeometry:
    """Zero-pose points of the right leg (hip frame, mm) that the closed-form IK needs; all from
    the model (frames of data/robot.toml), none typed in."""
    roll_y: float        # hip roll axis (along +x) at y = roll_y, z = 0
    plane_dy: float      # lateral offset of the pitch plane from the roll axis
    o2: np.ndarray       # hip pitch axis (x, z) in the pitch plane
    v1: np.ndarray       # hip pitch axis -> knee axis (x, z)
    v2: np.ndarray       # knee axis -> ankle pitch axis (x, z)
    ankle_h: float       # ankle (frame 8 origin) above the sole point when the sole is level


def leg_geometry(robot: Robot = ROBOT) -> LegGeometry:
    f = model.leg_frames(model.RIGHT, np.zeros(5), robot=robot)
    o1, o3, o5, o7, o9 = (f[i][:3, 3] for i in (1, 3, 5, 7, 9))
    return LegGeometry(roll_y=o1[1], plane_dy=o3[1] - o1[1], o2=o3[[0, 2]], v1=(o5 - o3)[[0, 2]],
                       v2=(o7 - o5)[[0, 2]], ankle_h=o7[2] - o9[2])


LEG = leg_geometry()
# The knee is kept IK_KNEE_MARGIN_DEG short of the leg's reach peak (q3 about -23 deg), where the
# IK is singular (a um of reach turns the knee by 0.1 mrad and the knee would jump between
# instants); a target beyond is clamped to the margin and the fitness sees the foot distance.
IK_KNEE_MARGIN_DEG = 10.0
IK_COS_MARGIN = math.cos(math.radians(IK_KNEE_MARGIN_DEG))


def ik_right(target, geo: LegGeometry = LEG) -> np.ndarray:
    """Right-leg joints (P, 5) rad that put the sole point at ``target`` (P, 3) (hip-relative,
    mm) with the sole level: q5 = -q1, q4 = -(q2 + q3). Closed form: hip roll from the lateral
    plane, then the two-link hip pitch / knee triangle (flexed knee branch).
    Out-of-reach targets are clamped to the nearest reachable pose (the fitness sees the error)."""
    t = np.atleast_2d(np.asarray(target, dtype=float)).copy()
    t[:, 2] += geo.ankle_h                       # ankle pitch axis above the level sole
    wy, wz = t[:, 1] - geo.roll_y, t[:, 2]
    r2 = wy * wy + wz * wz
    h = -np.sqrt(np.maximum(r2 - geo.plane_dy ** 2, 1e-9))
    q1 = np.arctan2(wz, wy) - np.arctan2(h, geo.plane_dy)
    q1 = (q1 + np.pi) % (2 * np.pi) - np.pi
    dx, dz = t[:, 0] - geo.o2[0], h - geo.o2[1]
    l1, l2 = np.hypot(*geo.v1), np.hypot(*geo.v2)
    beta0 = np.arctan2(geo.v2[1], geo.v2[0]) - np.arctan2(geo.v1[1], geo.v1[0])
    c = np.clip((dx * dx + dz * dz - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0, IK_COS_MARGIN)
    # knee flexion branch: the hip-ankle distance peaks at b = -beta0 (about -23 deg); the walking
    # branch is the more flexed one, continuous down to the knee's limit
    b = -np.arccos(c) - beta0
    vx = geo.v1[0] + np.cos(b) * geo.v2[0] - np.sin(b) * geo.v2[1]
    vz = geo.v1[1] + np.sin(b) * geo.v2[0] + np.cos(b) * geo.v2[1]
    a = np.arctan2(dz, dx) - np.arctan2(vz, vx)
    a = (a + np.pi) % (2 * np.pi) - np.pi
    return np.stack([q1, a, b, -(a + b), -q1], 1)


def ik_legs(hip, feet, robot: Robot = ROBOT) -> tuple[np.ndarray, np.ndarray]:
    """Both legs (right, left: (P, 5) rad) for hips (P, 3) and the instant's feet (2, 3), saturated
    to the joint limits. The left leg is the mirror image: IK of the mirrored target, negated."""
    hip = np.atleast_2d(hip)
    lo, hi = np.radians(robot.joint_min_deg), np.radians(robot.joint_max_deg)
    qr = np.clip(ik_right(feet[0][None] - hip), lo, hi)
    ql = -np.clip(ik_right(model.mirror_y(feet[1][None] - hip)), lo, hi)
    return qr, ql


def ik_legs_limited(hip, ref: "InstantRef", fp: "GaFixed") -> tuple[np.ndarray, np.ndarray]:
    """ik_legs, then the joint-rate limit (``max_step``, as ga_fitness): each of q1..q4 within the
    previous instant's joint +- max_step, q5 = -q1 again. A clamped leg leaves its foot or tilts
    its sole, which the fitness sees; the returned joints never step further than the limit."""
    qr, ql = ik_legs(hip, ref.feet)
    if fp.max_step_bam and ref.prev_q_bam is not None:
        prev = rad_from_bam(np.asarray(ref.prev_q_bam, dtype=np.int64)).reshape(2, 4)
        lim = float(rad_from_bam(fp.max_step_bam))
        for q, pq in ((qr, prev[0]), (ql, prev[1])):
            q[:, :4] = np.clip(q[:, :4], pq - lim, pq + lim)
            q[:, 4] = -q[:, 0]
    return qr, ql


# ---------------------------------------------------------------- ranges and the GA
def joint_limits_bam(robot: Robot = ROBOT) -> tuple[np.ndarray, np.ndarray]:
    """(8,) lower and upper limits of the joint genes, signed bam32 (left: -max..-min).

    The C side uses MODEL_JOINT_MIN/MAX_BAM, generated from the same robot.toml."""
    lo = bam_from_deg(robot.joint_min_deg[:4])
    hi = bam_from_deg(robot.joint_max_deg[:4])
    return np.concatenate([lo, -hi]), np.concatenate([hi, -lo])


def gene_ranges(reff: dict, fp: GaFixed) -> tuple[np.ndarray, np.ndarray]:
    """As ga_gene_ranges: ref +- band saturated to the joint limits; hip ref +- band."""
    llo, lhi = joint_limits_bam()
    lo = np.empty(GENES, dtype=np.int64)
    hi = np.empty(GENES, dtype=np.int64)
    qref = np.asarray(reff["q_bam"]).reshape(8)
    band = np.asarray(fp.band, dtype=np.int64)
    for g in range(JOINT_GENES):
        a, b = qref[g] - band[g], qref[g] + band[g]
        if a > lhi[g]:
            lo[g] = hi[g] = lhi[g]
        elif b < llo[g]:
            lo[g] = hi[g] = llo[g]
        else:
            lo[g], hi[g] = max(a, llo[g]), min(b, lhi[g])
    lo[HIP_X:] = reff["hip_um"] - band[HIP_X:]
    hi[HIP_X:] = reff["hip_um"] + band[HIP_X:]
    prev = reff.get("prev_q_bam")
    if fp.max_step_bam and prev is not None and not fp.flags & FLAG_IK:
        # joint-rate limit (as ga_gene_ranges): within prev +- max_step; when that misses the band,
        # the limit wins (the point of prev +- max_step nearest the band)
        for g in range(JOINT_GENES):
            a, b = int(prev[g]) - fp.max_step_bam, int(prev[g]) + fp.max_step_bam
            if b < lo[g]:
                lo[g] = hi[g] = b
            elif a > hi[g]:
                lo[g] = hi[g] = a
            else:
                lo[g], hi[g] = max(int(lo[g]), a), min(int(hi[g]), b)
    return lo, hi


def track_ranges(lo, hi, warm, track_um: int):
    """Tracking band (as ga_run_instant): hip genes within warm +- track, inside ref +- band."""
    lo, hi = lo.copy(), hi.copy()
    for g in range(HIP_X, GENES):
        w = min(max(int(warm[g]), int(lo[g])), int(hi[g]))
        lo[g], hi[g] = max(int(lo[g]), w - track_um), min(int(hi[g]), w + track_um)
    return lo, hi


def reference_genes(reff: dict, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    g = np.concatenate([np.asarray(reff["q_bam"]).reshape(8), reff["hip_um"]]).astype(np.int64)
    return np.clip(g, lo, hi)


@dataclass
class GaResult:
    genes: np.ndarray          # (11,) int64: best individual
    fitness_um: int
    ref_fitness_um: int
    terms: object              # terms of the best (Terms row, or whatever a custom fitness gives)
    evals: int
    gens_run: int
    skipped: bool
    history: list = field(default_factory=list)   # best fitness (um) after each generation


def _converged(fit: list[int], conv_q16: int) -> bool:
    n = len(fit)
    mean = sum(fit) // n
    var = sum((f - mean) ** 2 for f in fit) // n
    return (math.isqrt(var) << 16) < mean * conv_q16


def _tournament(rng: XorShift32, fit: list[int]) -> int:
    i = rng.range(0, len(fit) - 1)
    j = rng.range(0, len(fit) - 1)
    return j if fit[j] < fit[i] else i


def _nonuniform_factor(g: int, gmax: int, b: int) -> int:
    t = Q16 - ((g << 16) // gmax)
    f = Q16
    for _ in range(b):
        f = (f * t) >> 16
    return f


def _mutate(rng: XorShift32, fp: GaFixed, lo, hi, gen: int, c: list[int]) -> bool:
    if (rng.next() >> 16) >= fp.pm_q16:
        return False
    g = rng.range(HIP_X if fp.flags & FLAG_IK else 0, GENES - 1)
    if not fp.flags & FLAG_NONUNIFORM:
        c[g] = rng.range(int(lo[g]), int(hi[g]))
    else:
        up = rng.next() >> 31
        r = rng.next() >> 16
        f = _nonuniform_factor(gen, fp.gens, fp.nonuniform_b)
        span = int(hi[g]) - c[g] if up else c[g] - int(lo[g])
        delta = (span * r * f) >> 32
        c[g] = min(max(c[g] + delta if up else c[g] - delta, int(lo[g])), int(hi[g]))
    return True


def run_custom(fit_fn, fp: GaFixed, seed: int, lo, hi, start, warm=None) -> GaResult:
    """The GA with any batch fitness ``fit_fn(genes (P, 11) int64) -> (F int array, terms)``
    where ``terms`` has ``.row(i)`` and ``.zmp_err`` in mm (or ``zmp_err_um``). As ga_run_custom."""
    bad = fp.check()
    if bad:
        raise ValueError(f"GA parameter field {bad} out of range")
    lo = [int(v) for v in lo]
    hi = [int(v) for v in hi]
    pop = fp.pop
    if warm is not None and fp.flags & FLAG_WARM_START:
        start = warm     # the unoptimized pose is the previous instant's best, carried over
    s = [min(max(int(v), a), b) for v, a, b in zip(start, lo, hi)]
    f0, t0 = fit_fn(np.array([s], dtype=np.int64))
    best = GaResult(np.array(s, dtype=np.int64), int(f0[0]), int(f0[0]), t0.row(0), 1, 0, False)
    zerr_um = int(np.floor(t0.zmp_err[0] * 1000.0)) if not hasattr(t0, "zmp_err_um") else int(t0.zmp_err_um[0])
    if fp.gate_um >= 0 and zerr_um <= fp.gate_um:
        best.skipped = True
        return best
    rng = XorShift32(seed)

    def keep(rows, fits, terms, idx):
        for k, i in enumerate(idx):
            if fits[k] < best.fitness_um:
                best.genes = np.array(rows[i], dtype=np.int64)
                best.fitness_um = int(fits[k])
                best.terms = terms.row(k)

    popl = []
    for i in range(pop):
        if i == 0 and warm is not None and fp.flags & FLAG_WARM_START:
            popl.append([min(max(int(v), a), b) for v, a, b in zip(warm, lo, hi)])
        elif fp.flags & FLAG_IK:     # joints follow from the hip: draw only the hip genes
            popl.append(s[:HIP_X] + [rng.range(lo[g], hi[g]) for g in range(HIP_X, GENES)])
        else:
            popl.append([rng.range(lo[g], hi[g]) for g in range(GENES)])
    fa, ta = fit_fn(np.array(popl, dtype=np.int64))
    fit = [int(v) for v in fa]
    best.evals += pop
    keep(popl, fit, ta, range(pop))
    best.gens_run = 1
    best.history.append(best.fitness_um)
    lam = fp.lambda_q16
    g0 = HIP_X if fp.flags & FLAG_IK else 0     # first searched gene
    for gen in range(1, fp.gens):
        if fp.conv_q16 and _converged(fit, fp.conv_q16):
            break
        new, nfit, dirty = [], [], []
        if fp.flags & FLAG_ELITISM:
            b = min(range(pop), key=lambda i: (fit[i], i))
            new.append(list(popl[b]))
            nfit.append(fit[b])
            dirty.append(False)
        while len(new) < pop:
            a = _tournament(rng, fit)
            b = _tournament(rng, fit)
            p1, p2 = popl[a], popl[b]
            fc = [fit[a], fit[b]]
            if (rng.next() >> 16) < fp.pc_q16:
                c1, c2 = [], []
                for g in range(g0):          # IK mode: joint genes unused, passed on (as ga.c)
                    c1.append(p2[g])
                    c2.append(p1[g])
                for g in range(g0, GENES):
                    w = ((p1[g] - p2[g]) * lam + 32768) >> 16
                    c1.append(min(max(p2[g] + w, lo[g]), hi[g]))
                    c2.append(min(max(p1[g] - w, lo[g]), hi[g]))
                ch, dr = [c1, c2], [True, True]
            else:
                ch, dr = [list(p1), list(p2)], [False, False]
            for k in range(2):
                dr[k] = _mutate(rng, fp, lo, hi, gen, ch[k]) or dr[k]
                # as ga.c: a child equal to a parent in the searched genes (from g0) keeps its
                # fitness (deterministic: no evaluation)
                if dr[k] and list(ch[k][g0:]) == list(p1[g0:]):
                    fc[k], dr[k] = fit[a], False
                elif dr[k] and list(ch[k][g0:]) == list(p2[g0:]):
                    fc[k], dr[k] = fit[b], False
            for k in range(2):
                if len(new) < pop:
                    new.append(ch[k])
                    nfit.append(fc[k])
                    dirty.append(dr[k])
        idx = [i for i in range(pop) if dirty[i]]
        if idx:
            fd, td = fit_fn(np.array([new[i] for i in idx], dtype=np.int64))
            for k, i in enumerate(idx):
                nfit[i] = int(fd[k])
            best.evals += len(idx)
            keep(new, [int(v) for v in fd], td, idx)
        popl, fit = new, nfit
        best.gens_run += 1
        best.history.append(best.fitness_um)
    return best


def run_instant(ref: InstantRef, fp: GaFixed, seed: int, warm=None, form: str = "corrected") -> GaResult:
    """One instant: gate, then the GA (as ga_run_instant)."""
    reff = ref.fixed()
    lo, hi = gene_ranges(reff, fp)
    if fp.track_um and warm is not None:
        lo, hi = track_ranges(lo, hi, warm, fp.track_um)
    start = reference_genes(reff, lo, hi)
    res = run_custom(lambda g: fitness_batch(ref, fp, g, form), fp, seed, lo, hi, start, warm)
    if fp.flags & FLAG_IK:    # report the joints the hip implies
        qr, ql = ik_legs_limited(res.genes[HIP_X:][None] / 1000.0, ref, fp)
        res.genes[:JOINT_GENES] = bam_from_rad(np.concatenate([qr[0, :4], ql[0, :4]]))
    return res


def predicted_genes(done: list, flags: int):
    """Warm genes for the next instant (as ga_replan): the previous best, or with FLAG_PREDICT
    its constant-velocity extrapolation 2 g[i-1] - g[i-2]."""
    if not done:
        return None
    if flags & FLAG_PREDICT and len(done) >= 2:
        return 2 * done[-1].genes - done[-2].genes
    return done[-1].genes


def previous_deviations(refs: list[InstantRef], out: list[GaResult]) -> np.ndarray:
    """(2, 2) x, y CoM deviation from the target of instants i-1 and i-2 (the first instant of the
    walk counts as at rest on its target: zeros before it), mm."""
    dev = np.zeros((2, 2))
    for k in (1, 2):
        if len(out) >= k:
            j = len(out) - k
            com = out[j].terms.com if getattr(out[j].terms, "com", None) is not None else None
            if com is None:
                continue
            dev[k - 1] = np.asarray(com)[:2] - np.asarray(refs[j].com_target)[:2]
    if len(out) == 1:
        dev[1] = dev[0]     # standing before the walk: the first pose held
    return dev


def replan(refs: list[InstantRef], fp: GaFixed, run_seed: int, progress=None) -> list[GaResult]:
    """Every instant in order, instant i warm-starting from i-1 when the flag is set (ga_replan)."""
    out: list[GaResult] = []
    for i, ref in enumerate(refs):
        warm = predicted_genes(out, fp.flags)
        if warm is not None and fp.w_smooth_q16:
            ref = replace(ref, prev_hip=warm[HIP_X:] / 1000.0)
        if out and fp.max_step_bam:
            ref = replace(ref, prev_q_bam=out[-1].genes[:JOINT_GENES].copy())
        if fp.flags & FLAG_COM and ref.com_target is not None:
            ref = replace(ref, prev_dev=previous_deviations(refs, out))
        out.append(run_instant(ref, fp, instant_seed(run_seed, i), warm))
        if progress is not None:
            progress(1)
    return out


# ---------------------------------------------------------------- smoothing
def smooth_fourier(x, h: int) -> np.ndarray:
    """Least-squares truncated Fourier series (harmonics 0..h) of a periodic, uniformly sampled
    trajectory: the truncated DFT. 2h < len(x)."""
    x = np.asarray(x, dtype=float)
    n = len(x)
    if not 0 <= 2 * h < n:
        raise ValueError(f"harmonics = {h} must satisfy 0 <= 2*harmonics < samples = {n}")
    c = np.fft.rfft(x)
    c[h + 1:] = 0.0
    return np.fft.irfft(c, n)


# ---------------------------------------------------------------- support polygon
def sole_corners(centre, yaw: float = 0.0, robot: Robot = ROBOT) -> np.ndarray:
    """The 4 floor corners (x, y) of a sole rectangle centred on a sole point, mm."""
    hl, hw = robot.sole_length_mm / 2.0, robot.sole_width_mm / 2.0
    c, s = math.cos(yaw), math.sin(yaw)
    pts = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
    return np.asarray(centre)[:2] + pts @ np.array([[c, s], [-s, c]])


def convex_hull(pts: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (monotone chain) of 2-D points."""
    p = sorted(map(tuple, np.asarray(pts, dtype=float)))
    if len(p) <= 2:
        return np.array(p)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    lower, upper = [], []
    for q in p:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], q) <= 0:
            lower.pop()
        lower.append(q)
    for q in reversed(p):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], q) <= 0:
            upper.pop()
        upper.append(q)
    return np.array(lower[:-1] + upper[:-1])


def support_polygon(ref: InstantRef) -> np.ndarray:
    if ref.poly is not None:
        return ref.poly
    pts = [sole_corners(ref.feet[s]) for s in (0, 1) if ref.contact[s]]
    return convex_hull(np.concatenate(pts))


def polygon_margin(poly: np.ndarray, p) -> float:
    """Signed distance (mm) from p to the edges of a CCW convex polygon: > 0 inside."""
    p = np.asarray(p, dtype=float)
    m = math.inf
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        e = b - a
        n = np.array([-e[1], e[0]]) / np.hypot(*e)   # inward normal of a CCW polygon
        m = min(m, float((p - a) @ n))
    return m


# ---------------------------------------------------------------- the gait reference adapter
def refs_from_gait(g) -> list[InstantRef]:
    """Per-instant references of a marcha.gait.reference.GaitRef (the issue-3 sampler)."""
    from marcha.gait import reference as gait
    out = []
    for i in range(len(g)):
        sup = int(g.support[i])
        contact = (sup in (gait.SUPPORT_RIGHT, gait.SUPPORT_BOTH), sup in (gait.SUPPORT_LEFT, gait.SUPPORT_BOTH))
        out.append(InstantRef(q=np.array([g.q_right[i][:4], g.q_left[i][:4]]), hip=np.array(g.hip[i], dtype=float),
                              acc=np.array(g.hip_acc[i], dtype=float), feet=np.array(g.foot[i], dtype=float),
                              zmp_ref=np.array(g.zmp[i], dtype=float), contact=contact, t=float(g.t[i]),
                              poly=np.asarray(g.poly[i], dtype=float)))
    return out


# ---------------------------------------------------------------- a synthetic reference for tests
def sway_refs(n: int = 12, sway_mm: float = 20.0, period_s: float = 1.0, crouch_deg: float = 15.0,
              zmp_gain: float = 1.0) -> list[InstantRef]:
    """A small self-contained reference (tests, vectors): the robot crouched in double support,
    swaying its hip sideways sinusoidally (y = sway sin(2 pi t / period)); ZMP reference
    zmp_gain * (the hip's y); joint references the crouch; feet fixed on the floor."""
    c = math.radians(crouch_deg)
    q_right = np.array([0.0, c, -2.0 * c, c, 0.0])
    sole0 = model.sole_point(model.RIGHT, q_right)
    hz = -sole0[2]
    feet = np.array([model.sole_point(model.RIGHT, q_right, (0, 0, hz)),
                     model.sole_point(model.LEFT, -q_right, (0, 0, hz))])
    feet[:, 2] = 0.0
    out = []
    for i in range(n):
        t = i * period_s / n
        w = 2.0 * math.pi / period_s
        y = sway_mm * math.sin(w * t)
        ay = -sway_mm * w * w * math.sin(w * t)
        out.append(InstantRef(q=np.array([q_right[:4], -q_right[:4]]), hip=np.array([0.0, y, hz]),
                              acc=np.array([0.0, ay, 0.0]), feet=feet.copy(),
                              zmp_ref=np.array([feet[0, 0], zmp_gain * y]), t=t))
    return out


# ---------------------------------------------------------------- whole-gait results and figures
@dataclass
class GaitRun:
    refs: list
    results: list
    fp: GaFixed
    ga: object

    @property
    def hip(self) -> np.ndarray:
        return np.array([r.genes[HIP_X:] for r in self.results]) / 1000.0

    def joints_rad(self) -> tuple[np.ndarray, np.ndarray]:
        """Optimized right/left joints (n, 5) rad (q5 as the GA's mode sets it)."""
        # in IK mode the joint genes are the IK's (rate-limited) q1..q4 and q5 = -q1
        return leg_angles(np.array([r.genes for r in self.results]), self.fp.flags)


def optimize_gait(refs: list[InstantRef], ga, progress=None) -> GaitRun:
    fp = ga_fixed(ga)
    return GaitRun(refs, replan(refs, fp, ga.seed, progress), fp, ga)


def pose_terms(refs: list[InstantRef], qr: np.ndarray, ql: np.ndarray, hip: np.ndarray, form: str = "corrected"):
    """ZMP, ZMP error, foot errors and tilt of a whole trajectory of poses (n, 5), hips (n, 3)."""
    soles, normals, com = pose_batch(qr, ql, hip)
    acc = np.array([r.acc for r in refs])
    zr = np.array([r.zmp_ref for r in refs])
    den = acc[:, 2] + ROBOT.g_mm_s2
    zmp = np.stack([com[:, 0] - com[:, 2] * acc[:, 0] / den, com[:, 1] - com[:, 2] * acc[:, 1] / den], 1)
    feet = np.array([r.feet for r in refs])
    foot = np.linalg.norm(soles - feet, axis=2)
    tilt = np.degrees(np.arcsin(np.clip(np.hypot(normals[..., 0], normals[..., 1]), 0, 1)))
    margin = np.array([polygon_margin(support_polygon(r), z) for r, z in zip(refs, zmp)])
    return {"zmp": zmp, "zmp_err": np.linalg.norm(zmp - zr, axis=1), "foot_err": foot, "tilt": tilt,
            "margin": margin}


def summary(refs: list[InstantRef], qr, ql, hip, evals=None) -> dict:
    """The issue's figures for one trajectory: mm, degrees, evaluations."""
    t = pose_terms(refs, qr, ql, hip)
    q = np.degrees(np.concatenate([qr[:, :4], ql[:, :4]], 1))
    qref = np.degrees(np.array([r.q.reshape(8) for r in refs]))
    dq = np.abs(np.diff(q, axis=0))
    out = {"instants": len(refs), "zmp_mean_mm": float(t["zmp_err"].mean()), "zmp_max_mm": float(t["zmp_err"].max()),
           "inside_pct": float((t["margin"] > 0).mean() * 100.0), "margin_min_mm": float(t["margin"].min()),
           "foot_mean_mm": float(t["foot_err"].mean()), "foot_max_mm": float(t["foot_err"].max()),
           "tilt_mean_deg": float(t["tilt"].mean()), "tilt_max_deg": float(t["tilt"].max()),
           "jump_max_deg": float(dq.max()),
           "jump_excess_max_deg": float(np.abs(np.diff(q - qref, axis=0)).max()),
           "ref_dev_mean_deg": float(np.abs(q - qref).mean())}
    if evals is not None:
        out["evals_mean"] = float(np.mean(evals))
        out["evals_max"] = int(np.max(evals))
    return out


def smooth_joints(q: np.ndarray, harmonics: int, samples_per_cycle: float) -> np.ndarray:
    """Fourier-smooth each column of a walk's joint trajectories (n, k). The walk starts and ends
    standing, so it is one period; ``harmonics`` per gait cycle (two steps) scale with its length.
    ``harmonics`` 0 is no smoothing (as the firmware's planner: no smoothing slices), not the mean."""
    if harmonics == 0:
        return np.array(q, dtype=float, copy=True)
    n = q.shape[0]
    h = int(round(harmonics * n / samples_per_cycle))
    h = min(max(h, 0), (n - 1) // 2)
    # the hip x advances over the walk: fit the deviation from the straight line between the
    # first and the last sample (zero for a trajectory that is periodic over the walk)
    ramp = q[:1] + (q[-1:] - q[:1]) * (np.arange(n)[:, None] / max(n - 1, 1))
    d = q - ramp
    return ramp + np.stack([smooth_fourier(d[:, k], h) for k in range(q.shape[1])], 1)


def optimize_report(ps, progress=None) -> dict:
    """`marcha optimize`'s run and figures for a ParamSet: the gait reference, the GA run, its
    joints, the smoothed joints and hip, and the summaries before / after / smoothed."""
    from marcha.gait import reference as gait
    from marcha.optimize import consistent      # the played-consistent hip ([ga] correct, fitness)
    g0 = gait.reference(ps.gait)
    g, refs = consistent.gait_refs(ps, g0)
    ga = ps.ga
    run = optimize_gait(refs, ga, progress)
    qr, ql = run.joints_rad()
    hip = run.hip
    evals = [r.evals for r in run.results]
    sq = smooth_joints(np.concatenate([qr, ql], 1), ga.harmonics, 2 * ps.gait.samples_per_step)
    s_hip = smooth_joints(hip, ga.harmonics, 2 * ps.gait.samples_per_step)
    return {"params": ps, "gait": g, "gait0": g0, "refs": refs, "run": run, "qr": qr, "ql": ql, "hip": hip,
            "sqr": sq[:, :5], "sql": sq[:, 5:], "s_hip": s_hip,
            "before": summary(refs, g0.q_right, g0.q_left, g0.hip),
            "after": summary(refs, qr, ql, hip, evals),
            "skipped": sum(r.skipped for r in run.results),
            "smoothed": summary(refs, sq[:, :5], sq[:, 5:], s_hip)}


def format_summary(s: dict) -> str:
    lines = [f"  ZMP error:     mean {s['zmp_mean_mm']:6.2f} mm, max {s['zmp_max_mm']:6.2f} mm",
             f"  ZMP inside the support polygon: {s['inside_pct']:5.1f} % of {s['instants']} instants, "
             f"smallest margin {s['margin_min_mm']:6.2f} mm",
             f"  foot error:    mean {s['foot_mean_mm']:6.2f} mm, max {s['foot_max_mm']:6.2f} mm",
             f"  sole tilt:     mean {s['tilt_mean_deg']:6.2f} deg, max {s['tilt_max_deg']:6.2f} deg",
             f"  joint step:    max {s['jump_max_deg']:6.2f} deg between neighbouring instants "
             f"(beyond the reference's own motion: {s['jump_excess_max_deg']:6.2f} deg); "
             f"mean deviation from the human reference {s['ref_dev_mean_deg']:5.2f} deg"]
    if "evals_mean" in s:
        lines.append(f"  evaluations:   mean {s['evals_mean']:6.1f}, max {s['evals_max']} per instant")
    return "\n".join(lines)


def load_gait_refs(params_file=None):
    """A parameter file (None: the defaults) -> (ParamSet, its GaitRef, the per-instant references).
    A refused file raises marcha.gait.paramfile.ParamFileRejected."""
    from marcha.gait import paramfile
    from marcha.gait import reference as gait
    from marcha.optimize import consistent
    ps = paramfile.load_param_file(params_file).params if params_file else params.default_params()
    g, refs = consistent.gait_refs(ps, gait.reference(ps.gait))
    return ps, g, refs
