"""The state estimate against the physics world's truth during a walk [physics, Python playback].

The estimator's twin (marcha.sense.estimator, equal to lib/estimator on test/vectors/estimator_vectors.h)
is driven by synthetic sensors made from marcha.physics.World directly (marcha.sense.synth): the
MPU-6050's registers from the torso's angular velocity and the specific force at the chip's
mounting point (robot.toml [imu] position_mm), through a first-order 44 Hz low-pass (the DLPF), with
the data sheet's noise and a zero-rate bias the calibration at rest removes; the sole cells' counts
from each sole's contact forces (bilinear split over the cells, the FSR curve, 1 count of noise);
the present positions in AX units. The cells sit at the corners of the sole box, where it meets
the floor (robot.toml [soles] cells_mm): they carry each foot's resultant (its force at its CoP,
split over the cells as a rigid plate on four cells shares it). The truth: the torso's roll and pitch, each sole's CoP from its
contacts, the CoM (World.com) relative to the support sole in the torso's heading. Issue 23's
targets: attitude <= 1 deg RMS, CoP <= 5 mm RMS.
"""
import math

import mujoco
import numpy as np
import pytest

from marcha.gait.paramfile import parse_param_tables
from marcha.optimize.walks import walk_joints
from marcha.physics import walk
from marcha.physics.servo import CENTRE, UNITS_PER_DEG
from marcha.physics.readings import rpy_of
from marcha.physics.world import World
from marcha.sense import estimator as est
from marcha.sense import calibrate, parts, synth

DLPF_HZ = 44.0


def _rz(yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def run(k=4, tau_att_ms=2000, reads_per_tick=10, bias_dps=(1.5, -0.8, 0.4), seed=1, settle_s=2.0, source="ik",
        cell_error=None, gains=(1000,) * 8, gait=None, offset_mg=(0.0, 0.0, 0.0)):
    """Play a k-step walk in the World with the twin estimating every 10 ms tick; one dict a tick.
    cell_error: (8,) each cell's sensitivity error (0.06 = reads 6 % high; None: none); gains: the
    cells' calibration (per mille, as [app] sole_gain_*)."""
    ps = parse_param_tables({"gait": {"k": k, **(gait or {})}})[0]
    traj = walk.trajectory(*walk_joints(ps, source), source)
    w = World()
    goals = walk.tick_goals(traj, w)
    w.reset_standing(traj.q[0], hip_xy=traj.hip[0][:2])
    w.set_goals(goals[0])
    m, d = w.model, w.data
    torso = m.body("torso").id
    soles = [m.geom(n).id for n in ("r_sole", "l_sole")]
    floor = m.geom("floor").id
    r_imu = parts.IMU.position_mm / 1000.0
    rng = np.random.default_rng(seed)
    alpha = 0.001 / (0.001 + 1.0 / (2.0 * math.pi * DLPF_HZ))
    lp_w, lp_f = np.zeros(3), np.array([0.0, 0.0, parts.G_UM_S2 / 1000.0])
    e = est.Estimator(est.EstConfig(tau_att_ms=tau_att_ms))
    q_present, cursor = traj.q[0].copy(), 0
    cal, bias_q7, abias_q7, calibrated = [], np.zeros(3, dtype=np.int64), np.zeros(3, dtype=np.int64), False
    acc, vel = np.zeros(6), np.zeros(6)
    n_settle = int(round(settle_s / 0.01))
    rows = []
    for kt in range(n_settle + len(goals) + 50):
        if n_settle <= kt < n_settle + len(goals):
            w.set_goals(goals[kt - n_settle])
        for _ in range(10):                      # 1 kHz: the chip's internal rate
            w.step(1)
            mujoco.mj_rnePostConstraint(m, d)
            mujoco.mj_objectAcceleration(m, d, mujoco.mjtObj.mjOBJ_BODY, torso, acc, 1)
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, torso, vel, 1)
            om, al = vel[:3], acc[:3]
            f = acc[3:] + np.cross(al, r_imu) + np.cross(om, np.cross(om, r_imu))   # at the chip, with gravity
            lp_w += alpha * (om - lp_w)
            lp_f += alpha * (f * 1000.0 - lp_f)
        raw = synth.imu_registers(lp_w, lp_f, bias_dps, rng, offset_mg=offset_mg)
        if not calibrated and kt >= 20:          # lib/mpu6050's calibration: 128 samples at rest
            cal.append(raw)
            if len(cal) == 128:
                (bias_q7, abias_q7), calibrated = synth.calibrate(cal), True
                e.reset_attitude(synth.decode(raw, bias_q7, accel_bias_q7=abias_q7)[1])
        g_u, a_u = synth.decode(raw, bias_q7, accel_bias_q7=abias_q7) if calibrated else synth.decode(raw)
        imu = {"fresh": True, "calibrated": calibrated, "gyro_urad_s": g_u, "accel_um_s2": a_u}
        p9, r9 = w.sole_poses()
        c = d.contact
        pts, fs = [[], []], [[], []]
        for i in range(d.ncon):
            g = c.geom[i][0] + c.geom[i][1] - floor
            if g not in soles:
                continue
            f_ = soles.index(g)
            loc = r9[f_].T @ (c.pos[i] * 1000.0 - p9[f_])     # frame 9: y left, z forward
            pts[f_].append([loc[2], loc[1]])
            fs[f_].append(d.efc_force[c.efc_address[i] + np.arange(4)].sum())
        t_cop, t_f, cells = np.full((2, 2), np.nan), np.zeros(2), []
        for f_ in range(2):
            P, F = np.array(pts[f_]).reshape(-1, 2), np.array(fs[f_])
            t_f[f_] = F.sum()
            cop = (P * F[:, None]).sum(0) / t_f[f_] if t_f[f_] > 0 else np.zeros(2)
            if t_f[f_] > 0.3:
                t_cop[f_] = cop
            # the foot rests on its four cells: they carry its resultant (force at the CoP)
            cells.append(synth.cell_forces(cop, t_f[f_], f_))
        cell_n = np.concatenate(cells) * (1.0 + (np.zeros(8) if cell_error is None else np.asarray(cell_error)))
        counts = synth.counts(cell_n, rng)
        s = est.soles_update(counts, gains)
        pos = w.servos.positions(w.servo_angles())
        for _ in range(reads_per_tick):          # the bus schedule's round-robin present reads
            j, cursor = cursor, (cursor + 1) % 10
            q_present[j] = (np.radians((pos[j] - CENTRE) / UNITS_PER_DEG) - w.zero_rad[j]) * w.dir[j]
        o = e.update(imu, s, q_present)
        rpy = rpy_of(w.torso_rotation())
        t_com = _rz(rpy[2]).T @ (w.com() - p9[o.support])
        bam16 = [int(round(v * 65536 / (2 * math.pi))) for v in (o.roll, o.pitch)]
        rows.append({"walking": n_settle <= kt < n_settle + len(goals), "rpy": rpy, "o": o, "t_cop": t_cop, "t_f": t_f,
                     "t_com": t_com, "counts": counts, "calibrated": calibrated,
                     "f_v": calibrate.vertical_specific_force_mm_s2(raw[:3].tolist() + [0] * 4, *bam16)})
    return rows


def figures(rows) -> dict:
    W = [r for r in rows if r["walking"]]
    tilt = []
    for r in W:   # the angle between the estimated and the true up vectors
        o = r["o"]
        ue = np.array([-math.sin(o.pitch), math.sin(o.roll) * math.cos(o.pitch), math.cos(o.roll) * math.cos(o.pitch)])
        ro, pi = r["rpy"][:2]
        ut = np.array([-math.sin(pi), math.sin(ro) * math.cos(pi), math.cos(ro) * math.cos(pi)])
        tilt.append(math.degrees(math.acos(min(1.0, float(ue @ ut)))))
    out = {"tilt_rms_deg": float(np.sqrt(np.mean(np.square(tilt)))), "tilt_max_deg": float(np.max(tilt)),
           "true_tilt_max_deg": float(np.degrees(np.abs(np.array([r["rpy"][:2] for r in W])).max()))}
    for f in range(2):
        loaded = [r for r in W if r["t_f"][f] > 1.0 and r["o"].flags & (est.F_LOADED_R << f)]
        d = np.array([np.hypot(*(r["o"].cop_mm[f] - r["t_cop"][f])) for r in loaded])
        out[f"cop_rms_mm_{f}"] = float(np.sqrt(np.mean(d ** 2)))
        out[f"cop_n_{f}"] = len(loaded)
        out[f"force_rms_n_{f}"] = float(np.sqrt(np.mean([(r["o"].force_n[f] - r["t_f"][f]) ** 2 for r in loaded])))
    ce = np.array([r["o"].com_mm - r["t_com"] for r in W])
    out["com_rms_mm"] = np.sqrt((ce ** 2).mean(0))
    out["zmp_ticks"] = sum(1 for r in W if r["o"].flags & est.F_ZMP) / len(W)
    return out


@pytest.fixture(scope="module")
def nominal():
    return figures(run())


def test_attitude_and_cop_meet_the_targets(nominal):
    f = nominal
    assert f["true_tilt_max_deg"] > 1.5          # the torso does rock: the figure measures something
    assert f["tilt_rms_deg"] <= 1.0, f
    for foot in range(2):
        assert f[f"cop_n_{foot}"] > 200          # ticks of stance on each foot in the 4 steps
        assert f[f"cop_rms_mm_{foot}"] <= 5.0, f
        assert f[f"force_rms_n_{foot}"] <= 0.2, f
    assert f["zmp_ticks"] > 0.99


def test_com_from_the_present_positions(nominal):
    # every joint read every tick (return delay 0): the CoM relative to the support sole within 3 mm RMS
    assert (nominal["com_rms_mm"] <= 3.0).all(), nominal["com_rms_mm"]


def test_com_with_the_factory_round_robin_reads():
    # one read a tick (the AX's factory return delay: each joint every 100 ms): the CoM lags
    f = figures(run(reads_per_tick=1))
    assert f["tilt_rms_deg"] <= 1.0
    assert (f["com_rms_mm"] <= 6.0).all() and f["com_rms_mm"][1] > 2.0, f["com_rms_mm"]


@pytest.mark.parametrize("tau_ms,bias,offset", [(1000, (2.0, 2.0, -1.0), (0.0, 0.0, 0.0)),
                                                (5000, (-15.0, 8.0, 3.0), (45.0, -30.0, 70.0))])
def test_attitude_across_the_time_constant_and_bias(tau_ms, bias, offset):
    """The gain's plausible range (1-5 s), zero-rate offsets up to the data sheet's 20 deg/s and
    zero-g offsets up to its 50 mg (x, y) / 80 mg (z), calibrated away at rest (a 50 mg offset
    left in would tilt the estimate by 2.9 deg)."""
    f = figures(run(tau_att_ms=tau_ms, bias_dps=bias, seed=7, offset_mg=offset))
    assert f["tilt_rms_deg"] <= 1.0, f


def test_cop_across_the_cells_part_to_part_spread():
    """The FSR 402's part-to-part spread (+-6 %, uncalibrated) and its single-part repeatability
    (+-2 %, what stays after `marcha calibrate soles`), drawn per cell: the CoP error they leave."""
    rng = np.random.default_rng(3)
    for spread, limit in ((0.06, 2.5), (0.02, 1.0)):   # measured 1.48 / 0.77 and 0.31 / 0.47 mm
        f = figures(run(cell_error=rng.uniform(-spread, spread, 8)))
        for foot in range(2):
            assert f[f"cop_rms_mm_{foot}"] <= limit, (spread, f)


SLOW_IN_PLACE = {"T": 3.0, "Tss": 2.4, "Tsd": 0.6, "Lp": 0.0, "Zx": 40.0, "Zy": 20.0}   # `marcha calibrate soles`' walk


def test_calibration_recovers_each_cells_gain():
    """`marcha calibrate soles`' fit (marcha.sense.calibrate) on the samples of its walk (standing, then
    four slow steps in place: the weight on each foot in turn), cells up to 17 % apart (the FSR 402's
    part-to-part figure is 6 % at one sigma): each gain within 4 % of the one that undoes its cell's
    error (measured 3.8 %), and the CoP error it leaves halved or better. At the default gait's 1 s steps the floor
    force departs from m f_v by 8 % rms (impacts the IMU's 44 Hz low-pass smooths): the fit needs
    the slow walk."""
    err = np.array([0.12, -0.08, 0.05, -0.15, 0.10, 0.02, -0.06, 0.17])
    rows = run(k=4, cell_error=err, gait=SLOW_IN_PLACE)
    use = [r for r in rows if r["calibrated"]]
    fit = calibrate.fit_gains([r["counts"] for r in use], [r["f_v"] for r in use])
    assert np.abs(fit.gains - 1.0 / (1.0 + err)).max() < 0.04, (fit.gains, 1 / (1 + err))
    assert fit.residual_rms < 0.02 and (fit.loaded > 100).all()
    before = figures(run(cell_error=err))
    after = figures(run(cell_error=err, gains=fit.permille()))
    for foot in range(2):
        assert after[f"cop_rms_mm_{foot}"] < 0.5 * before[f"cop_rms_mm_{foot}"], (before, after)


def test_calibration_refuses_what_it_cannot_fit():
    rows = run(k=2, gait=SLOW_IN_PLACE)
    use = [r for r in rows if r["calibrated"]]
    counts = np.array([r["counts"] for r in use])
    f_v = [r["f_v"] for r in use]
    dead = counts.copy()
    dead[:, 5] = 0                               # a cell that never reads
    with pytest.raises(calibrate.CalibrationError, match=r"cell\(s\) 5 \(left front-inner\)"):
        calibrate.fit_gains(dead, f_v)
    hand = np.array(f_v) * np.where(np.arange(len(f_v)) % 100 < 50, 1.0, 1.3)   # a hand carrying 23 %, now and then
    with pytest.raises(calibrate.CalibrationError, match="something else carried it"):
        calibrate.fit_gains(counts, hand)
    still = np.repeat(counts[:1], len(counts), axis=0)         # one load distribution only
    with pytest.raises(calibrate.CalibrationError, match="do not separate"):
        calibrate.fit_gains(still, f_v[:1] * len(counts))
    with pytest.raises(calibrate.CalibrationError, match="samples: at least"):
        calibrate.fit_gains(counts[:10], f_v[:10])

