"""The MPU-6050 IMU of the physics world (marcha.physics.sensors drives it from a World).

Figures from the part's datasheet and register map (robot.toml [imu], with their sources); what is
an assumption is said where it is used. Seeded: the same seed and the same calls give the same
readings bit for bit.

MPU-6050 (``Mpu6050``), per physics step (1 ms):

- input: MuJoCo's gyro and accelerometer at the "imu" site, whose frame is the chip's axes (the
  accelerometer reads the specific force a - g: +1 g up at rest);
- per part, drawn once from the seed: zero-rate offsets (+-20 deg/s bound), zero-g offsets
  (+-50 mg x, y, +-80 mg z), scale errors (+-3 %) and cross-axis sensitivities (+-2 %), each normal
  with a third of its bound as its standard deviation, cut at the bound;
- white noise at the datasheet's density (0.005 deg/s/sqrt(Hz), 400 ug/sqrt(Hz)) over the physics
  step's band (variance density^2 x fs / 2), then the digital low-pass filter of DLPF_CFG: a
  second-order Butterworth at the register map's -3 dB bandwidth (the register map gives the
  bandwidth and a delay, not the filter; the Butterworth's group delay beside the register map's
  delay is in docs/physics.md); the noise RMS that comes out is density x sqrt(ENBW);
- the sample rate: the registers latch the filter's output every (1 + SMPLRT_DIV) ms (DLPF on) or
  (1 + SMPLRT_DIV) / 8 ms (DLPF_CFG 0 or 7, delivered at the 1 ms steps);
- full scale of FS_SEL / AFS_SEL, rounded to the LSB, saturating at -32768 / 32767;
- PWR_MGMT_1: SLEEP, CYCLE (low-power cycling, not modelled) and a stopped clock (CLKSEL 7, the
  reserved 6, or 4 / 5: an external clock, which the GY-521 does not have) take no samples: the
  registers hold their last values (0 after power-up); on waking the filter restarts at its input;
- CONFIG EXT_SYNC_SET: the FSYNC pin is tied low on the GY-521, so the selected register's LSB
  reads 0; the self-test bits of GYRO_CONFIG / ACCEL_CONFIG are not modelled (no self-test response);
- TEMP_OUT: the world's constant temperature by the register map's conversion.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marcha.model.sensors import DEFAULT_SEED, IMU, ImuParams

G0 = 9.80665                # m/s^2 per g (the datasheets' g)

# the configuration registers' bits (RM-MPU-6000A-00 rev 4.2)
PWR_DEVICE_RESET, PWR_SLEEP, PWR_CYCLE, PWR_TEMP_DIS = 0x80, 0x40, 0x20, 0x08
PWR_RESERVED, CONFIG_RESERVED, FS_RESERVED = 0x10, 0xC0, 0x07
FS_SELF_TEST = 0xE0
POWER_ON_PWR_MGMT_1 = 0x40                 # register 107's reset value: asleep
IMU_PRESENT = 0x01


def butterworth2(fc_hz: float, fs_hz: float) -> tuple[float, float, float, float, float]:
    """(b0, b1, b2, a1, a2) of a second-order Butterworth low-pass at fc (bilinear transform,
    prewarped so that the -3 dB point is fc)."""
    k = math.tan(math.pi * min(fc_hz, 0.49 * fs_hz) / fs_hz)
    n = 1.0 + math.sqrt(2.0) * k + k * k
    b0 = k * k / n
    return b0, 2.0 * b0, b0, 2.0 * (k * k - 1.0) / n, (1.0 - math.sqrt(2.0) * k + k * k) / n


def filter_enbw_hz(fc_hz: float, fs_hz: float, n: int = 20000) -> float:
    """Equivalent noise bandwidth of butterworth2(fc, fs): (fs / 2) x the sum of its squared
    impulse response (white noise of variance d^2 fs / 2 comes out with variance d^2 x ENBW)."""
    b0, b1, b2, a1, a2 = butterworth2(fc_hz, fs_hz)
    z1 = z2 = 0.0
    s = 0.0
    for i in range(n):
        x = 1.0 if i == 0 else 0.0
        y = b0 * x + z1
        z1 = b1 * x - a1 * y + z2
        z2 = b2 * x - a2 * y
        s += y * y
    return fs_hz / 2.0 * s


def group_delay_ms(fc_hz: float) -> float:
    """DC group delay of the analog second-order Butterworth at fc: sqrt(2) / (2 pi fc)."""
    return math.sqrt(2.0) / (2.0 * math.pi * fc_hz) * 1000.0


def dlpf_index(config: int) -> int:
    """The DLPF_CFG of a CONFIG value; 7 (reserved) acts as 0 (the register map's 8 kHz row)."""
    c = config & 0x07
    return 0 if c == 7 else c


def sample_period_us(config: int, smplrt_div: int) -> int:
    """The sample rate's period: gyroscope output rate (8 kHz at DLPF_CFG 0 / 7, else 1 kHz) / (1 + div)."""
    base = 125 if config & 0x07 in (0, 7) else 1000
    return base * (1 + int(smplrt_div))


def noise_rms(imu: ImuParams, config: int, fs_hz: float = 1000.0) -> tuple[float, float]:
    """(gyro deg/s rms, accel g rms) of the model's noise after the DLPF of `config`."""
    i = dlpf_index(config)
    gy = imu.gyro_noise_dps_rthz * math.sqrt(filter_enbw_hz(imu.dlpf_gyro_hz[i], fs_hz))
    ac = imu.accel_noise_ug_rthz * 1e-6 * math.sqrt(filter_enbw_hz(imu.dlpf_accel_hz[i], fs_hz))
    return gy, ac


def _bounded_normal(rng: np.random.Generator, bound, sigma_of_bound: float, shape) -> np.ndarray:
    b = np.broadcast_to(np.asarray(bound, dtype=float), shape)
    return np.clip(rng.standard_normal(shape) * b * sigma_of_bound, -b, b)


def sat16(v) -> np.ndarray:
    return np.clip(np.floor(np.asarray(v, dtype=float) + 0.5), -32768, 32767).astype(np.int64)


def _sat16(x: float) -> int:
    v = math.floor(x + 0.5)
    return -32768 if v < -32768 else 32767 if v > 32767 else int(v)


@dataclass(frozen=True)
class ImuConfig:
    """The configuration registers as the firmware wrote them (the lockstep command's IMU block)."""
    pwr_mgmt_1: int = POWER_ON_PWR_MGMT_1
    smplrt_div: int = 0
    config: int = 0
    gyro_config: int = 0
    accel_config: int = 0
    present: bool = True

    @staticmethod
    def of(imu: ImuParams = IMU) -> "ImuConfig":
        """The configuration the firmware writes (robot.toml [imu])."""
        return ImuConfig(imu.pwr_mgmt_1, imu.smplrt_div, imu.config, imu.gyro_config, imu.accel_config, True)

    @property
    def sampling(self) -> bool:
        """The chip takes samples: awake, not cycling, a running internal or PLL clock."""
        clk = self.pwr_mgmt_1 & 0x07
        return self.present and not self.pwr_mgmt_1 & (PWR_SLEEP | PWR_CYCLE) and clk <= 3


class Mpu6050:
    """One MPU-6050 part (its offsets and errors drawn from the seed), stepped with the physics."""

    def __init__(self, seed: int = DEFAULT_SEED, imu: ImuParams = IMU, dt_s: float = 0.001):
        self.imu = imu
        self.dt_s = float(dt_s)
        self.fs_hz = 1.0 / self.dt_s
        part = np.random.default_rng([int(seed), 0x6050])
        sb = imu.sigma_of_bound
        self.zro_dps = _bounded_normal(part, imu.gyro_zro_dps, sb, (3,))
        self.zero_g = _bounded_normal(part, np.asarray(imu.accel_zero_g_mg) / 1000.0, sb, (3,))

        def matrix(scale_tol: float, cross: float) -> np.ndarray:
            m = np.eye(3) + np.diag(_bounded_normal(part, scale_tol, sb, (3,)))
            off = _bounded_normal(part, cross, sb, (3, 3))
            return m + off * (1.0 - np.eye(3))

        self.gyro_m = matrix(imu.gyro_scale_tolerance, imu.gyro_cross_axis)
        self.accel_m = matrix(imu.accel_scale_tolerance, imu.accel_cross_axis)
        # both in one: (specific force m/s^2, rate rad/s) -> (accel g, rate deg/s) with the offsets
        self._m6 = np.zeros((6, 6))
        self._m6[:3, :3] = self.accel_m / G0
        self._m6[3:, 3:] = self.gyro_m * (180.0 / math.pi)
        self._off6 = np.concatenate([self.zero_g, self.zro_dps])
        self._noise = np.random.default_rng([int(seed), 0x6051])
        self.cfg = ImuConfig()
        self._coef_cache: dict[int, tuple] = {}
        self._set_filter(self.cfg.config)
        self._z1 = [0.0] * 6
        self._z2 = [0.0] * 6
        self._fresh = True                  # the filter restarts at its next input
        self.t_us = 0
        self.regs = [0] * 7                         # AX, AY, AZ, TEMP, GX, GY, GZ (0 after power-up)
        self.samples = 0

    # the filter ------------------------------------------------------------------------------------
    def _set_filter(self, config: int) -> None:
        i = dlpf_index(config)
        c = self._coef_cache.get(i)
        if c is None:
            ca = butterworth2(self.imu.dlpf_accel_hz[i], self.fs_hz)
            cg = butterworth2(self.imu.dlpf_gyro_hz[i], self.fs_hz)
            c = tuple(np.array([ca[k]] * 3 + [cg[k]] * 3) for k in range(5))
            self._coef_cache[i] = c
        self._b0, self._b1, self._b2, self._a1, self._a2 = c
        self._cl = tuple(v.tolist() for v in c)
        self._dlpf = i

    def configure(self, cfg: ImuConfig) -> None:
        """New configuration registers (from the command frame); the filter keeps its state."""
        if cfg == self.cfg:
            return
        was = self.cfg.sampling
        self.cfg = cfg
        if dlpf_index(cfg.config) != self._dlpf:
            self._set_filter(cfg.config)
        if cfg.sampling and not was:
            self._fresh = True

    @property
    def noise_sigma(self) -> np.ndarray:
        """Per-step white noise before the DLPF: density x sqrt(fs / 2), accel (g) x 3, gyro (deg/s) x 3."""
        s = math.sqrt(self.fs_hz / 2.0)
        return np.array([self.imu.accel_noise_ug_rthz * 1e-6 * s] * 3 + [self.imu.gyro_noise_dps_rthz * s] * 3)

    def step(self, omega_rad_s, specific_force_m_s2, temperature_c: float | None = None) -> bool:
        """One physics step with the true angular velocity (rad/s) and specific force (m/s^2) in the
        chip's axes; returns whether the registers took a new sample."""
        t0 = self.t_us
        self.t_us += int(round(self.dt_s * 1e6))
        cfg = self.cfg
        if not cfg.sampling:
            return False
        imu = self.imu
        a, w = specific_force_m_s2, omega_rad_s
        a0, a1, a2, w0, w1, w2 = float(a[0]), float(a[1]), float(a[2]), float(w[0]), float(w[1]), float(w[2])
        m, off, sg = self._lists()
        e = self._noise.standard_normal(6).tolist()
        x = [m[i][0] * a0 + m[i][1] * a1 + m[i][2] * a2 + off[i] + e[i] * sg[i] for i in range(3)] + \
            [m[i][3] * w0 + m[i][4] * w1 + m[i][5] * w2 + off[i] + e[i] * sg[i] for i in range(3, 6)]
        b0, b1, b2, a1c, a2c = self._cl
        z1, z2 = self._z1, self._z2
        if self._fresh:                     # steady state at the input: y = x
            self._fresh = False
            for i in range(6):
                z1[i] = x[i] * (1.0 - b0[i])
                z2[i] = x[i] * (b2[i] - a2c[i])
        y = [0.0] * 6
        for i in range(6):
            yi = b0[i] * x[i] + z1[i]
            z1[i] = b1[i] * x[i] - a1c[i] * yi + z2[i]
            z2[i] = b2[i] * x[i] - a2c[i] * yi
            y[i] = yi
        self._y = y
        period = sample_period_us(cfg.config, cfg.smplrt_div)
        if self.t_us // period == t0 // period:
            return False
        afs, fs = (cfg.accel_config >> 3) & 3, (cfg.gyro_config >> 3) & 3
        r = self.regs
        ka, kg = imu.accel_lsb_per_g[afs], imu.gyro_lsb_per_dps[fs]
        r[0], r[1], r[2] = _sat16(y[0] * ka), _sat16(y[1] * ka), _sat16(y[2] * ka)
        r[4], r[5], r[6] = _sat16(y[3] * kg), _sat16(y[4] * kg), _sat16(y[5] * kg)
        if not cfg.pwr_mgmt_1 & PWR_TEMP_DIS:
            r[3] = imu.temp_register(imu.temperature_c if temperature_c is None else temperature_c)
        sync = (cfg.config >> 3) & 7           # EXT_SYNC_SET: FSYNC low -> that register's LSB 0
        if sync:
            k = (3, 4, 5, 6, 0, 1, 2)[sync - 1]   # TEMP, GX, GY, GZ, AX, AY, AZ
            r[k] = r[k] & ~1
        self.samples += 1
        return True

    def _lists(self):
        """(_m6, _off6, the noise sigmas) as plain lists, converted again when a test replaced one."""
        if getattr(self, "_sigma_v", None) is None:
            self._sigma_v = self.noise_sigma
        key = (id(self._m6), id(self._off6), id(self._sigma_v))
        if getattr(self, "_lists_key", None) != key:
            self._lists_key = key
            self._lists_v = (self._m6.tolist(), self._off6.tolist(), list(np.asarray(self._sigma_v, dtype=float)))
        return self._lists_v

    def registers(self) -> tuple[int, ...]:
        """AX, AY, AZ, TEMP, GX, GY, GZ as the data registers read (int16, the chip's axes)."""
        return tuple(int(v) for v in self.regs)
