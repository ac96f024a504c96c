"""The physics world's sensor models against their parts' datasheet figures (marcha.physics.sensors):
the MPU-6050 (LSB per unit, saturation, noise RMS at the configured bandwidth, the DLPF's -3 dB
point, offsets within the datasheet's bounds, sample rate, sleep), the FSR 402 (its curve at the
data sheet's points, part-to-part spread, hysteresis, drift), the ADC, and the cells' forces against
the contact truth while the robot stands and walks."""
import math

import numpy as np
import pytest

from marcha.gait.paramfile import parse_param_tables
from marcha.model.sensors import IMU, SOLES, load_imu, load_soles
from marcha.model.robot import robot_toml_text
from marcha.optimize.walks import walk_joints
from marcha.physics import sensors as S
from marcha.physics import imu
from marcha.physics import soles
from marcha.physics import walk
from marcha.physics.world import World


def ideal_imu(**cfg) -> imu.Mpu6050:
    """A part without offsets, scale or cross-axis errors and without noise."""
    m = imu.Mpu6050(seed=3)
    m._m6 = np.zeros((6, 6))
    m._m6[:3, :3] = np.eye(3) / imu.G0
    m._m6[3:, 3:] = np.eye(3) * 180.0 / math.pi
    m._off6 = np.zeros(6)
    m._sigma_v = np.zeros(6)
    m.configure(imu.ImuConfig(**{**imu.ImuConfig.of().__dict__, **cfg}))
    return m


def settle(m: imu.Mpu6050, omega=(0, 0, 0), f=(0, 0, imu.G0), n=400):
    for _ in range(n):
        m.step(np.asarray(omega, float), np.asarray(f, float))
    return m.registers()


# ---------------------------------------------------------------- MPU-6050
@pytest.mark.parametrize("afs", [0, 1, 2, 3])
def test_accelerometer_lsb_per_g_and_saturation(afs):
    """PS-MPU-6000A 6.2: 16384 / 8192 / 4096 / 2048 LSB/g at +-2 / 4 / 8 / 16 g, 16-bit saturation."""
    lsb = (16384, 8192, 4096, 2048)[afs]
    m = ideal_imu(accel_config=afs << 3)
    ax, ay, az = settle(m, f=(0.5 * imu.G0, -0.25 * imu.G0, imu.G0))[:3]
    assert (ax, ay, az) == (lsb // 2, -lsb // 4, lsb)
    fs_g = (2, 4, 8, 16)[afs]
    ax, ay, _ = settle(m, f=(1.5 * fs_g * imu.G0, -1.5 * fs_g * imu.G0, imu.G0))[:3]
    assert (ax, ay) == (32767, -32768)


@pytest.mark.parametrize("fs", [0, 1, 2, 3])
def test_gyro_lsb_per_dps_and_saturation(fs):
    """6.1: 131 / 65.5 / 32.8 / 16.4 LSB/(deg/s) at +-250 / 500 / 1000 / 2000 deg/s."""
    lsb = (131.0, 65.5, 32.8, 16.4)[fs]
    m = ideal_imu(gyro_config=fs << 3)
    r = settle(m, omega=np.radians([100.0, -10.0, 0.0]))
    assert r[4:] == (round(100 * lsb), round(-10 * lsb), 0)
    full = (250, 500, 1000, 2000)[fs]
    r = settle(m, omega=np.radians([1.2 * full, -1.2 * full, 0.0]))
    assert r[4:6] == (32767, -32768)


def test_temperature_register_is_the_register_maps_conversion():
    m = ideal_imu()
    t = settle(m, n=5)[3]
    assert t == round((25.0 - 36.53) * 340)
    assert t / 340 + 36.53 == pytest.approx(25.0, abs=1 / 340)


@pytest.mark.parametrize("cfg", [2, 3, 4])
def test_noise_rms_is_the_density_over_the_configured_bandwidth(cfg):
    """Rate noise 0.005 deg/s/sqrt(Hz), accel 400 ug/sqrt(Hz), through the DLPF: RMS = density x
    sqrt(ENBW); at DLPF_CFG 2 the datasheet's 'total RMS noise 0.05 deg/s (100 Hz)'."""
    m = imu.Mpu6050(seed=11)
    m.configure(imu.ImuConfig(0x01, 0, cfg, 0, 0))        # FS 250 deg/s, 2 g: the datasheet's conditions
    settle(m, n=50)
    regs = np.array([(m.step(np.zeros(3), np.array([0, 0, imu.G0])), m.registers())[1] for _ in range(30000)])
    gyro = regs[:, 4:].std(0) / 131.0
    acc = regs[:, :3].std(0) / 16384.0
    g_model, a_model = imu.noise_rms(IMU, cfg)
    assert gyro == pytest.approx([g_model] * 3, rel=0.05)
    assert acc == pytest.approx([a_model] * 3, rel=0.05)
    enbw_g = imu.filter_enbw_hz(IMU.dlpf_gyro_hz[cfg], 1000.0)
    assert g_model == pytest.approx(0.005 * math.sqrt(enbw_g))
    if cfg == 2:
        assert gyro.mean() == pytest.approx(0.05, rel=0.1)


@pytest.mark.parametrize("cfg", [1, 3, 5])
def test_dlpf_minus_3db_point_is_the_register_maps_bandwidth(cfg):
    m = ideal_imu(config=cfg)
    fc = IMU.dlpf_gyro_hz[cfg]
    amp = 200.0                        # deg/s
    out = []
    for k in range(4000):
        w = math.radians(amp) * math.sin(2 * math.pi * fc * k / 1000.0)
        m.step(np.array([w, 0, 0]), np.array([0, 0, imu.G0]))
        out.append(m.registers()[4])
    y = np.array(out[2000:]) / 65.5
    assert y.max() == pytest.approx(amp / math.sqrt(2), rel=0.04)


def test_offsets_are_within_the_datasheets_bounds_and_show_in_the_registers():
    parts = [imu.Mpu6050(seed=s) for s in range(300)]
    zro = np.array([p.zro_dps for p in parts])
    zg = np.array([p.zero_g for p in parts])
    assert np.abs(zro).max() <= 20.0 and np.abs(zg[:, :2]).max() <= 0.050 and np.abs(zg[:, 2]).max() <= 0.080
    # the bound is 3 sigma: the spread is a third of it
    assert zro.std() == pytest.approx(20.0 / 3, rel=0.15)
    assert zg[:, 2].std() == pytest.approx(0.080 / 3, rel=0.15)
    for p in parts:
        d = p.gyro_m - np.eye(3)
        assert np.abs(np.diag(d)).max() <= 0.03 + 1e-12 and np.abs(d - np.diag(np.diag(d))).max() <= 0.02 + 1e-12
        d = p.accel_m - np.eye(3)
        assert np.abs(np.diag(d)).max() <= 0.03 + 1e-12 and np.abs(d - np.diag(np.diag(d))).max() <= 0.02 + 1e-12
    # at rest the part's offsets are what the registers read on average
    p = parts[7]
    p.configure(imu.ImuConfig.of())
    regs = np.array([(p.step(np.zeros(3), np.array([0, 0, imu.G0])), p.registers())[1] for _ in range(4000)])[200:]
    assert regs[:, 4:].mean(0) / 65.5 == pytest.approx(p.zro_dps, abs=0.01)
    want_g = p.accel_m @ np.array([0, 0, 1.0]) + p.zero_g
    assert regs[:, :3].mean(0) / 8192 == pytest.approx(want_g, abs=6e-4)   # 3.8 s of 2.8 mg rms noise at 44 Hz: 0.15 mg


def test_seeded_parts_repeat_bit_for_bit_and_differ_between_seeds():
    def run(seed):
        m = imu.Mpu6050(seed=seed)
        m.configure(imu.ImuConfig.of())
        return [(m.step(np.array([0.1, 0, 0]), np.array([0, 0, imu.G0])), m.registers())[1] for _ in range(200)]
    assert run(5) == run(5)
    assert run(5) != run(6)


def test_sample_rate_divider_sleep_and_the_power_on_state():
    m = ideal_imu(smplrt_div=9)
    changes = 0
    last = m.registers()
    for k in range(200):
        m.step(np.array([math.radians(k), 0, 0]), np.array([0, 0, imu.G0]))
        if m.registers() != last:
            changes += 1
            last = m.registers()
    assert changes == 20                          # 1 kHz / (1 + 9) = 100 Hz over 0.2 s
    # power-on: PWR_MGMT_1 0x40 (asleep), registers 0; no sample while asleep
    p = imu.Mpu6050(seed=1)
    assert p.cfg.pwr_mgmt_1 == 0x40 and not p.cfg.sampling
    settle(p, n=10)
    assert p.registers() == (0,) * 7 and p.samples == 0
    p.configure(imu.ImuConfig.of())
    settle(p, n=10)
    held = p.registers()
    assert held[2] > 7000
    p.configure(imu.ImuConfig(**{**imu.ImuConfig.of().__dict__, "pwr_mgmt_1": 0x41}))   # SLEEP again
    settle(p, f=(0, 0, -imu.G0), n=10)
    assert p.registers() == held
    for pwr in (0x07, 0x04, 0x21):               # clock stopped, external clock absent, cycle mode
        assert not imu.ImuConfig(**{**imu.ImuConfig.of().__dict__, "pwr_mgmt_1": pwr}).sampling
    assert not imu.ImuConfig(present=False).sampling


def test_ext_sync_set_clears_the_selected_lsb_fsync_tied_low():
    for sync, k in ((1, 3), (2, 4), (5, 0), (7, 2)):
        m = ideal_imu(config=(sync << 3) | 3)
        for _ in range(50):
            m.step(np.radians([33.3, 0, 0]), np.array([0.0, 0.0, imu.G0 * 1.0001]))
            assert m.registers()[k] % 2 == 0


# ---------------------------------------------------------------- FSR 402, divider, ADC
def test_fsr_curve_at_the_data_sheets_points():
    f = np.array(SOLES.fsr.curve_force_n)
    assert SOLES.fsr_ohm(f) == pytest.approx([30000.0, 6000.0, 1000.0, 250.0])
    # log-log between them; open (10 MOhm) below half the actuation force; > 10 kOhm below actuation
    assert SOLES.fsr_ohm(math.sqrt(10.0)) == pytest.approx(math.sqrt(6000.0 * 1000.0))
    assert SOLES.fsr_ohm(0.0) == pytest.approx(10e6) and SOLES.fsr_ohm(0.05) == pytest.approx(10e6)
    assert SOLES.fsr_ohm(0.15) > 30000.0
    assert (np.diff(SOLES.fsr_ohm(np.linspace(0.0, 50.0, 500))) <= 0).all()
    # the divider (3.3 kOhm to GND) and the 12-bit ADC at the curve's points
    counts = SOLES.counts(f)
    want = np.floor(3300.0 / (np.array([30000.0, 6000.0, 1000.0, 250.0]) + 3300.0) * 4096 + 0.5)
    assert list(counts) == list(want)
    # 0..15 N spans most of the range; the nominal inverse recovers the force
    assert SOLES.counts(0.0) <= 2 and SOLES.counts(15.0) > 3300
    ff = np.array([0.3, 1.0, 4.0, 12.0])
    assert SOLES.force_of_counts(SOLES.counts(ff)) == pytest.approx(ff, rel=0.02)
    assert SOLES.force_of_counts([0, 1, 20]) == pytest.approx([0.0, 0.0, 0.0])


def test_fsr_part_to_part_spread_is_six_percent_one_sigma():
    k = np.concatenate([soles.FsrCells(seed=s).k_part for s in range(200)])
    assert k.std() == pytest.approx(0.06, rel=0.12) and abs(k.mean() - 1.0) < 0.01
    assert np.abs(k - 1.0).max() <= 0.18


def test_fsr_hysteresis_is_ten_percent_between_loading_and_unloading():
    c = soles.FsrCells(seed=2)
    c.drift[:] = 0.0
    up = [c.step(np.full(8, f))[0] for f in np.linspace(0.0, 12.0, 400)]
    down = [c.step(np.full(8, f))[0] for f in np.linspace(12.0, 0.0, 400)]
    fs = np.linspace(0.0, 12.0, 400)
    i = np.searchsorted(fs, 5.0)
    r_up, r_down = up[i], down[::-1][i]
    assert (r_up - r_down) / r_up == pytest.approx(0.10, abs=0.005)
    nominal = SOLES.fsr_ohm(fs[i] * c.k_part[0] * c.k_rep[0])
    assert r_down < nominal < r_up


def test_fsr_drift_under_constant_load_is_within_five_percent_per_decade():
    c = soles.FsrCells(seed=4)
    r = [c.step(np.full(8, 8.0)) for _ in range(10000)]      # 10 s at 8 N
    change = 1.0 - r[-1] / r[0]
    assert (change >= 0).all()
    bound = 0.05 * math.log10(1 + 10.0)
    assert (change <= bound + 1e-9).all() and change.max() > 0.2 * bound
    assert change == pytest.approx(c.drift * (math.log10(11.0) - math.log10(1.001)), rel=1e-3)


def test_fsr_repeatability_is_drawn_per_actuation():
    c = soles.FsrCells(seed=9)
    ks = []
    for _ in range(300):
        c.step(np.full(8, 5.0))
        ks.append(c.k_rep.copy())
        c.step(np.zeros(8))
    ks = np.array(ks)
    assert ks.std() == pytest.approx(0.02, rel=0.15)


def test_adc_noise_averaging_and_bits():
    a = soles.Adc(seed=3)
    ohm = np.full(8, 2000.0)
    ideal = 3300.0 / 5300.0 * 4096
    spread = {}
    for avg in (1, 4, 32):
        a.configure(12, avg)
        assert a.noise_lsb == pytest.approx(1.0 / math.sqrt(avg))
        r = np.array([a.read(ohm) for _ in range(4000)], dtype=float)
        assert r.mean() == pytest.approx(ideal, abs=0.15 if avg < 32 else 0.5)
        spread[avg] = r.std()
    # 1 LSB rms at one conversion, / sqrt(averaging), plus the rounding's 1/12 LSB^2
    assert spread[1] == pytest.approx(math.sqrt(1.0 + 1 / 12), rel=0.1)
    assert spread[4] == pytest.approx(math.sqrt(0.25 + 1 / 12), rel=0.15)
    assert spread[32] < spread[4]
    a.configure(10, 32)
    assert np.array([a.read(ohm) for _ in range(200)]).max() <= 1023
    a.configure(16, 4)
    assert a.read(np.full(8, 0.0)).max() == 65535
    for bits, avg in ((11, 4), (12, 3)):
        with pytest.raises(ValueError, match="adc_"):
            a.configure(bits, avg)


# ---------------------------------------------------------------- cells: sum and CoP
def test_distribution_keeps_the_sum_and_the_cop_inside_the_cells():
    """The rigid plate on four cells (the kinematic SITL's soles): sum and CoP exact inside."""
    cells = SOLES.cells_mm[0]
    lim = np.abs(cells).max(0)
    rng = np.random.default_rng(1)
    for _ in range(2000):
        p = rng.uniform(-lim, lim)
        f, used = soles.distribute(10.0, p, cells)
        assert (f >= -1e-12).all()
        assert f.sum() == pytest.approx(10.0, abs=1e-12)
        assert soles.cells_cop(f, cells) == pytest.approx(p, abs=1e-9)
        assert soles._Plate(cells)(10.0, *p) == pytest.approx(list(f), abs=1e-12)
        both = soles.Soles(seed=1)
        both.step_loads((10.0, 0.0), (p, None))
        assert both.forces[:4] == pytest.approx(f) and (both.forces[4:] == 0).all()
    # at the centre each carries a quarter; on a corner all of it; outside the cells: clipped
    assert soles.distribute(8.0, (0, 0), cells)[0] == pytest.approx([2, 2, 2, 2])
    assert soles.distribute(8.0, tuple(cells[0]), cells)[0] == pytest.approx([8, 0, 0, 0])
    f, used = soles.distribute(8.0, (lim[0] + 8, 0), cells)
    assert list(used) == [lim[0], 0] and f.sum() == pytest.approx(8.0)


def test_cells_are_at_the_support_rectangles_corners_in_channel_order():
    """Cell order 0 front-outer, 1 front-inner, 2 rear-outer, 3 rear-inner; outer = away from the
    midline (right foot: -y, left: +y); the corners of [foot]'s 100 x 60 mm rectangle; the MuJoCo
    sites where the sole frame puts them."""
    c = SOLES.cells_mm
    for foot, outer in ((0, -1.0), (1, 1.0)):
        front, inner = c[foot][:, 0] > 0, np.sign(c[foot][:, 1]) == -outer
        assert list(front) == [True, True, False, False] and list(inner) == [False, True, False, True]
        assert sorted(map(tuple, np.abs(c[foot]))) == [(50.0, 30.0)] * 4
    w = World()
    sole_p, sole_r = w.sole_poses()
    for ch, name in enumerate(f"{s}_cell{k}" for s in "rl" for k in range(4)):
        foot, cell = divmod(ch, 4)
        want = sole_p[foot] + (sole_r[foot][:, 2] * c[foot][cell][0] + sole_r[foot][:, 1] * c[foot][cell][1])
        assert w.data.site_xpos[w.model.site(name).id] * 1000 == pytest.approx(want, abs=1e-9)


def _foot_check(w, s, stats):
    n, cop = w.foot_loads()
    cs = w.cop_in_sole(cop)
    for k in (0, 1):
        cell_f = s.soles.forces[4 * k:4 * k + 4]
        assert cell_f.sum() == pytest.approx(n[k], abs=1e-9)
        if n[k] < 0.5:
            continue
        stats["loaded"] += 1
        got = soles.cells_cop(cell_f, SOLES.cells_mm[k])
        stats["err"] = max(stats["err"], float(np.hypot(*(got - cs[k]))))


def test_cells_reproduce_the_feet_forces_and_cop_while_standing():
    w = World()
    q = np.radians([0, 20, -40, 20, 0, 0, -20, 40, -20, 0])
    w.reset_standing(q)
    s = S.WorldSensors(w)
    s.configure(imu.ImuConfig.of(), 12, 4)
    stats = {"loaded": 0, "err": 0.0}
    for _ in range(1000):
        w.step(1)
        s.step()
        _foot_check(w, s, stats)
    assert stats["loaded"] == 2000 and stats["err"] < 1e-6
    n, _ = w.foot_loads()
    assert n.sum() == pytest.approx(w.total_mass_kg() * 9.80665, rel=0.01)
    # the ADC sees both feet loaded, within the spread of the nominal curve
    counts = np.array(s.counts())
    nominal = SOLES.counts(s.soles.forces)
    assert (np.abs(counts - nominal) < 0.25 * nominal).all()
    # standing still the IMU reads 1 g up (+-4 g: 8192 LSB/g) within the zero-g and scale bounds
    ax, ay, az = s.registers()[:3]
    assert abs(az - 8192) < 8192 * (0.080 + 0.03 + 0.01) and abs(ax) < 8192 * 0.12 and abs(ay) < 8192 * 0.12


def test_cells_reproduce_the_feet_forces_and_cop_while_walking():
    """Every 1 ms step of a 2-step IK walk: the cells' forces sum to each sole's contact force, and
    their CoP is the contacts' (the contact points lie at the sole box's corners, where the cells
    are, up to the tilt of a rocking sole)."""
    ps = parse_param_tables({"gait": {"k": 2}})[0]
    traj = walk.trajectory(*walk_joints(ps, "ik"), "ik")
    w = World()
    goals = walk.tick_goals(traj, w)
    w.reset_standing(traj.q[0], hip_xy=traj.hip[0][:2])
    s = S.WorldSensors(w)
    s.configure(imu.ImuConfig.of(), 12, 4)
    stats = {"loaded": 0, "err": 0.0}
    for g in goals:
        w.set_goals(g)
        for _ in range(10):
            w.step(1)
            s.step()
            _foot_check(w, s, stats)
    assert stats["loaded"] > 0.6 * 2 * 10 * len(goals)
    assert stats["err"] < 0.5
    # the IMU saw the walk: the torso's rates within the gyro's range, never saturated
    assert max(abs(v) for v in s.registers()[4:]) < 32767


def test_the_loaders_refuse_bad_tables():
    text = robot_toml_text()
    with pytest.raises(ValueError, match="torso_from_chip"):
        load_imu(text.replace("torso_from_chip = [1, 2, 3]", "torso_from_chip = [1, 1, 3]"))
    with pytest.raises(ValueError, match="bits"):
        load_soles(text.replace("bits = 12", "bits = 11"))
    with pytest.raises(ValueError, match="cells_mm"):
        load_soles(text.replace("cells_mm = [[50.0, -30.0], ", "cells_mm = ["))
    with pytest.raises(ValueError, match="rectangle"):
        load_soles(text.replace("cells_mm = [[50.0, -30.0], ", "cells_mm = [[45.0, -30.0], "))
