"""The sensor parts' constants, read from data/robot.toml ([imu], [soles], docs/hardware.md).

- ``IMU``: the MPU-6050's mounting in the torso frame (hip frame C), its axis mapping, the
  configuration the firmware writes and the datasheet figures the physics world's model uses;
- ``SOLES``: the FSR 402 cells' centres in each sole frame, the divider, the ADC and the FSR's
  datasheet figures, with ``fsr_ohm(force)`` (the nominal resistance-force curve) and
  ``counts(force)`` (the nominal ADC reading through the divider).

The sole frame: origin the sole point (frame 9 of marcha.model.kinematics), x forward along the
foot, y to the robot's left, in the sole plane (frame 9's z, y axes). Cell order in a foot: 0
front-outer, 1 front-inner, 2 rear-outer, 3 rear-inner; channel c = foot x 4 + cell (foot 0 right).
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass

import numpy as np

from marcha.model.robot import robot_toml_text

CELLS_PER_FOOT = 4
CHANNELS = 8
# the seed of the physics world's sensor parts when none is given: one draw of the parts' spreads and
# noise (marcha.physics.imu, marcha.physics.soles)
DEFAULT_SEED = 1


@dataclass(frozen=True)
class ImuParams:
    part: str
    i2c_address: int
    position_mm: np.ndarray            # chip centre in the torso frame
    torso_from_chip: tuple[int, int, int]
    pwr_mgmt_1: int
    smplrt_div: int
    config: int
    gyro_config: int
    accel_config: int
    temperature_c: float
    gyro_lsb_per_dps: tuple[float, ...]
    gyro_full_scale_dps: tuple[float, ...]
    gyro_scale_tolerance: float
    gyro_cross_axis: float
    gyro_zro_dps: float
    gyro_noise_dps_rthz: float
    accel_lsb_per_g: tuple[float, ...]
    accel_full_scale_g: tuple[float, ...]
    accel_scale_tolerance: float
    accel_cross_axis: float
    accel_zero_g_mg: tuple[float, float, float]
    accel_noise_ug_rthz: float
    temp_lsb_per_c: float
    temp_offset_c: float
    dlpf_accel_hz: tuple[float, ...]
    dlpf_accel_delay_ms: tuple[float, ...]
    dlpf_gyro_hz: tuple[float, ...]
    dlpf_gyro_delay_ms: tuple[float, ...]
    sigma_of_bound: float

    @property
    def chip_to_torso(self) -> np.ndarray:
        """The rotation R (3 x 3, signed permutation) with torso = R @ chip."""
        r = np.zeros((3, 3))
        for i, m in enumerate(self.torso_from_chip):
            r[i, abs(m) - 1] = 1.0 if m > 0 else -1.0
        return r

    def temp_register(self, celsius: float) -> int:
        """TEMP_OUT at a temperature (the register map's conversion inverted)."""
        return int(round((celsius - self.temp_offset_c) * self.temp_lsb_per_c))


@dataclass(frozen=True)
class FsrParams:
    part: str
    curve_force_n: tuple[float, ...]
    curve_ohm: tuple[float, ...]
    actuation_n: float
    open_ohm: float
    repeatability_single: float
    repeatability_part: float
    hysteresis: float
    drift_per_decade: float
    drift_t0_s: float


@dataclass(frozen=True)
class SoleParams:
    cells_mm: np.ndarray               # (2 feet, 4 cells, 2) in the sole frame, foot 0 right
    pins: tuple[int, ...]
    fixed_ohm: float
    supply_v: float
    fsr: FsrParams
    adc_bits: int
    adc_averaging: int
    adc_vref_v: float
    adc_noise_lsb12: float

    def fsr_ohm(self, force_n) -> np.ndarray:
        """The FSR 402's nominal resistance (Ohm) at a force (N): log-log interpolation of the data
        sheet's curve, its end segments extended; below the actuation force the switch-like break,
        log-linear in force to the open resistance at half the actuation force, open below."""
        f = np.asarray(force_n, dtype=float)
        fx = np.log(np.asarray(self.fsr.curve_force_n))
        ry = np.log(np.asarray(self.fsr.curve_ohm))
        lf = np.log(np.maximum(f, 1e-12))
        slope_hi = (ry[-1] - ry[-2]) / (fx[-1] - fx[-2])
        lr = np.interp(lf, fx, ry)
        lr = np.where(lf > fx[-1], ry[-1] + slope_hi * (lf - fx[-1]), lr)
        f_act = self.fsr.actuation_n
        r_act = float(np.exp(np.interp(math.log(f_act), fx, ry)))
        lo = f < f_act
        t = np.clip((f_act - f) / (f_act / 2.0), 0.0, 1.0)            # 0 at actuation, 1 at half of it
        l_break = math.log(r_act) + t * (math.log(self.fsr.open_ohm) - math.log(r_act))
        return np.exp(np.where(lo, l_break, lr))

    def ratio(self, fsr_ohm) -> np.ndarray:
        """The divider's output as a fraction of the supply (= of the ADC reference: ratiometric)."""
        r = np.asarray(fsr_ohm, dtype=float)
        return self.fixed_ohm / (r + self.fixed_ohm) * (self.supply_v / self.adc_vref_v)

    def counts_of_ratio(self, ratio, bits: int | None = None) -> np.ndarray:
        """The ADC's noiseless code for an input at ratio x the reference: the Kinetis ADC rounds (its
        code transitions lie at the half LSBs in 8..12-bit modes), clipped to 0..2^bits - 1."""
        n = 1 << (self.adc_bits if bits is None else int(bits))
        return np.clip(np.floor(np.asarray(ratio, dtype=float) * n + 0.5), 0, n - 1).astype(np.int64)

    def counts(self, force_n, bits: int | None = None) -> np.ndarray:
        """The nominal noiseless ADC reading of a cell carrying force_n (N)."""
        return self.counts_of_ratio(self.ratio(self.fsr_ohm(force_n)), bits)

    def force_of_counts(self, counts, bits: int | None = None) -> np.ndarray:
        """The nominal curve inverted: the force (N) whose noiseless reading is `counts` (the
        conversion the firmware's calibration starts from; 0 below the actuation force's code)."""
        n = 1 << (self.adc_bits if bits is None else int(bits))
        c = np.asarray(counts, dtype=float)
        ratio = np.clip(c / n, 1e-9, 1.0 - 1e-9) * (self.adc_vref_v / self.supply_v)
        r = self.fixed_ohm * (1.0 / ratio - 1.0)
        fx = np.log(np.asarray(self.fsr.curve_force_n))
        ry = np.log(np.asarray(self.fsr.curve_ohm))
        lr = np.log(r)
        slope_hi = (ry[-1] - ry[-2]) / (fx[-1] - fx[-2])
        lf = np.interp(-lr, -ry, fx)                 # ry falls with force: interpolate on -ry
        lf = np.where(lr < ry[-1], fx[-1] + (lr - ry[-1]) / slope_hi, lf)
        r_act = float(self.fsr_ohm(self.fsr.actuation_n))
        return np.where(r > r_act * (1.0 + 1e-9), 0.0, np.exp(lf))


def _tup(v) -> tuple:
    return tuple(float(x) for x in v)


def load_imu(text: str | None = None) -> ImuParams:
    d = tomllib.loads(text if text is not None else robot_toml_text())
    try:
        i = d["imu"]
        s = i["datasheet"]
    except KeyError as e:
        raise ValueError(f"robot.toml: missing table [imu] / [imu.datasheet] ({e.args[0]})") from None
    m = tuple(int(v) for v in i["torso_from_chip"])
    if sorted(abs(v) for v in m) != [1, 2, 3]:
        raise ValueError(f"robot.toml [imu] torso_from_chip = {list(m)}: a signed permutation of 1, 2, 3 expected")
    p = ImuParams(
        part=str(i["part"]), i2c_address=int(i["i2c_address"]),
        position_mm=np.array(i["position_mm"], dtype=float), torso_from_chip=m,
        pwr_mgmt_1=int(i["pwr_mgmt_1"]), smplrt_div=int(i["smplrt_div"]), config=int(i["config"]),
        gyro_config=int(i["gyro_config"]), accel_config=int(i["accel_config"]),
        temperature_c=float(i["temperature_c"]),
        gyro_lsb_per_dps=_tup(s["gyro_lsb_per_dps"]), gyro_full_scale_dps=_tup(s["gyro_full_scale_dps"]),
        gyro_scale_tolerance=float(s["gyro_scale_tolerance"]), gyro_cross_axis=float(s["gyro_cross_axis"]),
        gyro_zro_dps=float(s["gyro_zro_dps"]), gyro_noise_dps_rthz=float(s["gyro_noise_dps_rthz"]),
        accel_lsb_per_g=_tup(s["accel_lsb_per_g"]), accel_full_scale_g=_tup(s["accel_full_scale_g"]),
        accel_scale_tolerance=float(s["accel_scale_tolerance"]), accel_cross_axis=float(s["accel_cross_axis"]),
        accel_zero_g_mg=_tup(s["accel_zero_g_mg"]), accel_noise_ug_rthz=float(s["accel_noise_ug_rthz"]),
        temp_lsb_per_c=float(s["temp_lsb_per_c"]), temp_offset_c=float(s["temp_offset_c"]),
        dlpf_accel_hz=_tup(s["dlpf_accel_hz"]), dlpf_accel_delay_ms=_tup(s["dlpf_accel_delay_ms"]),
        dlpf_gyro_hz=_tup(s["dlpf_gyro_hz"]), dlpf_gyro_delay_ms=_tup(s["dlpf_gyro_delay_ms"]),
        sigma_of_bound=float(s["sigma_of_bound"]))
    for f in ("dlpf_accel_hz", "dlpf_accel_delay_ms", "dlpf_gyro_hz", "dlpf_gyro_delay_ms"):
        if len(getattr(p, f)) != 7:
            raise ValueError(f"robot.toml [imu.datasheet] {f}: 7 values (DLPF_CFG 0..6) expected")
    return p


def load_soles(text: str | None = None) -> SoleParams:
    d = tomllib.loads(text if text is not None else robot_toml_text())
    try:
        s = d["soles"]
        f, a = s["fsr"], s["adc"]
    except KeyError as e:
        raise ValueError(f"robot.toml: missing table [soles] / [soles.fsr] / [soles.adc] ({e.args[0]})") from None
    right = np.array(s["cells_mm"], dtype=float)
    if right.shape != (CELLS_PER_FOOT, 2):
        raise ValueError(f"robot.toml [soles] cells_mm: {CELLS_PER_FOOT} cells of (x, y) mm expected")
    xs, ys = sorted(set(right[:, 0])), sorted(set(right[:, 1]))
    if len(xs) != 2 or len(ys) != 2 or sorted(map(tuple, right)) != sorted((x, y) for x in xs for y in ys):
        raise ValueError("robot.toml [soles] cells_mm: the cells must be the corners of an axis-aligned rectangle")
    left = right * np.array([1.0, -1.0])
    if len(s["pins"]) != CHANNELS:
        raise ValueError(f"robot.toml [soles] pins: {CHANNELS} pins expected")
    bits = int(a["bits"])
    if bits not in (8, 10, 12, 16):
        raise ValueError(f"robot.toml [soles.adc] bits = {bits}: 8, 10, 12 or 16 expected")
    fsr = FsrParams(str(f["part"]), _tup(f["curve_force_n"]), _tup(f["curve_ohm"]), float(f["actuation_n"]),
                    float(f["open_ohm"]), float(f["repeatability_single"]), float(f["repeatability_part"]),
                    float(f["hysteresis"]), float(f["drift_per_decade"]), float(f["drift_t0_s"]))
    if list(fsr.curve_force_n) != sorted(fsr.curve_force_n) or list(fsr.curve_ohm) != sorted(fsr.curve_ohm, reverse=True):
        raise ValueError("robot.toml [soles.fsr]: curve_force_n must rise and curve_ohm fall")
    return SoleParams(np.stack([right, left]), tuple(int(p) for p in s["pins"]), float(s["fixed_ohm"]),
                      float(s["supply_v"]), fsr, bits, int(a["averaging"]), float(a["vref_v"]),
                      float(a["noise_lsb12"]))


IMU = load_imu()
SOLES = load_soles()
