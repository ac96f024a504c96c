"""The soles of the physics world: the FSR 402 cells and the Teensy's ADC (marcha.physics.sensors
drives them from a World).

Figures from the parts' datasheets (robot.toml [soles], with their sources); what is an assumption
is said where it is used. Seeded: the same seed and the same calls give the same counts bit for bit.

Soles (``Soles``): the cells sit at the four corners of the support rectangle, where the sole box
of the physics world meets the floor (MuJoCo's box-plane contacts are at the box's lower corners),
so each cell's force is the force of the sole contacts nearest to it (``World.cell_loads``, what
MuJoCo's touch sensors at the corner sites would sum): the cells' forces sum to the sole's contact
force and give its CoP. ``distribute`` shares a foot's force at a CoP among its cells as a rigid
plate on four equally compliant cells does (the kinematic SITL's synthetic soles). Then per cell
the FSR 402 (the data sheet's curve, part-to-part spread, actuation-to-actuation repeatability,
hysteresis and drift, seeded), the divider and the Teensy's ADC (rounding, noise, hardware
averaging, the configured bits).
"""
from __future__ import annotations

import math

import numpy as np

from marcha.model.sensors import CHANNELS, DEFAULT_SEED, SOLES, SoleParams

ADC_BITS = (8, 10, 12, 16)
ADC_AVERAGING = (1, 4, 8, 16, 32)


def distribute(force_n: float, cop_xy_mm, cells_xy_mm) -> tuple[np.ndarray, np.ndarray]:
    """A foot's normal force (N) at its CoP (sole frame, mm) shared by its four cells (sole frame,
    mm; an axis-aligned rectangle) as a rigid sole plate on four equally compliant cells shares it:
    the plane solution f_i = F / 4 (1 + s_x u + s_y v) (u, v the CoP in the rectangle's half sizes,
    s the cell's corner signs) while every cell stays loaded (|u| + |v| <= 1), else the plate lifts
    off the cell opposite the CoP and the three others carry it (statically determinate).
    Returns (forces (4,), the CoP used: the CoP clipped into the cells' rectangle)."""
    c = np.asarray(cells_xy_mm, dtype=float)
    lo, hi = c.min(0), c.max(0)
    mid, half = (lo + hi) / 2.0, (hi - lo) / 2.0
    p = np.clip(np.asarray(cop_xy_mm, dtype=float), lo, hi)
    u, v = (p - mid) / half
    sx, sy = np.sign(c[:, 0] - mid[0]), np.sign(c[:, 1] - mid[1])
    if abs(u) + abs(v) <= 1.0:
        f = force_n / 4.0 * (1.0 + sx * u + sy * v)
    else:
        su, sv = (1.0 if u >= 0 else -1.0), (1.0 if v >= 0 else -1.0)
        uu, vv = abs(u), abs(v)
        f = np.zeros(4)
        f[(sx == su) & (sy == sv)] = force_n * (uu + vv) / 2.0
        f[(sx == su) & (sy == -sv)] = force_n * (1.0 - vv) / 2.0
        f[(sx == -su) & (sy == sv)] = force_n * (1.0 - uu) / 2.0
    return f, p


class _Plate:
    """distribute() for one foot's cells, precomputed (plain floats: four cells a step)."""

    def __init__(self, cells_xy_mm):
        c = np.asarray(cells_xy_mm, dtype=float)
        lo, hi = c.min(0), c.max(0)
        self.lo, self.hi = tuple(lo), tuple(hi)
        self.mid, self.half = tuple((lo + hi) / 2.0), tuple((hi - lo) / 2.0)
        self.sx = tuple(1.0 if v > self.mid[0] else -1.0 for v in c[:, 0])
        self.sy = tuple(1.0 if v > self.mid[1] else -1.0 for v in c[:, 1])

    def __call__(self, force_n: float, x: float, y: float) -> list[float]:
        x = min(max(x, self.lo[0]), self.hi[0])
        y = min(max(y, self.lo[1]), self.hi[1])
        u, v = (x - self.mid[0]) / self.half[0], (y - self.mid[1]) / self.half[1]
        sx, sy = self.sx, self.sy
        if abs(u) + abs(v) <= 1.0:
            q = force_n / 4.0
            return [q * (1.0 + sx[i] * u + sy[i] * v) for i in range(4)]
        su, sv = (1.0 if u >= 0 else -1.0), (1.0 if v >= 0 else -1.0)
        uu, vv = abs(u), abs(v)
        out = [0.0] * 4
        for i in range(4):
            if sx[i] == su and sy[i] == sv:
                out[i] = force_n * (uu + vv) / 2.0
            elif sx[i] == su:
                out[i] = force_n * (1.0 - vv) / 2.0
            elif sy[i] == sv:
                out[i] = force_n * (1.0 - uu) / 2.0
        return out


def cells_cop(forces, cells_xy_mm) -> np.ndarray | None:
    """The CoP (sole frame, mm) the cells' forces give, None without load."""
    f = np.asarray(forces, dtype=float)
    s = f.sum()
    return None if s <= 1e-12 else (f @ np.asarray(cells_xy_mm, dtype=float)) / s


class FsrCells:
    """The eight FSR 402 cells (channel order) of one seeded set of parts, stepped with the physics:
    force (N) -> resistance (Ohm)."""

    def __init__(self, seed: int = DEFAULT_SEED, soles: SoleParams = SOLES, dt_s: float = 0.001):
        self.soles = soles
        self.dt_s = float(dt_s)
        f = soles.fsr
        part = np.random.default_rng([int(seed), 0x402])
        # part to part: the data sheet's figure is one standard deviation; cut at 3 sigma
        self.k_part = 1.0 + np.clip(part.standard_normal(CHANNELS) * f.repeatability_part,
                                    -3 * f.repeatability_part, 3 * f.repeatability_part)
        # drift: "< 5 % per log10(time)": each part's own rate, uniform below the bound
        self.drift = part.uniform(0.0, f.drift_per_decade, CHANNELS)
        self._rep = np.random.default_rng([int(seed), 0x403])
        self.k_rep = np.ones(CHANNELS)
        self.loaded_s = np.zeros(CHANNELS)           # time under load (0 while unloaded)
        self.loaded = np.zeros(CHANNELS, dtype=bool)
        self.width = -math.log(1.0 - f.hysteresis)   # the play of ln R: (R+ - R-) / R+ = hysteresis
        self._y = None                               # the play operator's output, ln R
        # the curve in logs (SoleParams.fsr_ohm, vectorised with its constants precomputed)
        self._fx = np.log(np.asarray(f.curve_force_n))
        self._ry = np.log(np.asarray(f.curve_ohm))
        self._slope_hi = (self._ry[-1] - self._ry[-2]) / (self._fx[-1] - self._fx[-2])
        self._l_act = float(np.interp(math.log(f.actuation_n), self._fx, self._ry))
        self._l_open = math.log(f.open_ohm)
        self._fxl, self._ryl = self._fx.tolist(), self._ry.tolist()
        self._slope_hi = float(self._slope_hi)
        # the per-cell state as plain lists (the step runs on them; the arrays are views for tests)
        self._k_rep_l, self._loaded_l, self._t_on_l = [1.0] * CHANNELS, [False] * CHANNELS, [0.0] * CHANNELS

    def log_ohm(self, force_n: np.ndarray) -> np.ndarray:
        """ln of SoleParams.fsr_ohm(force) (the same curve: test_physics_sensors checks it)."""
        fsr = self.soles.fsr
        lf = np.log(np.maximum(force_n, 1e-12))
        lr = np.interp(lf, self._fx, self._ry)
        hi = lf > self._fx[-1]
        if hi.any():
            lr[hi] = self._ry[-1] + self._slope_hi * (lf[hi] - self._fx[-1])
        lo = force_n < fsr.actuation_n
        if lo.any():
            t = np.minimum((fsr.actuation_n - force_n[lo]) / (fsr.actuation_n / 2.0), 1.0)
            lr[lo] = self._l_act + t * (self._l_open - self._l_act)
        return lr

    def _log_ohm1(self, f: float) -> float:
        """log_ohm of one force (plain floats: eight cells a step)."""
        fsr = self.soles.fsr
        if f < fsr.actuation_n:
            t = min((fsr.actuation_n - f) / (fsr.actuation_n / 2.0), 1.0)
            return self._l_act + t * (self._l_open - self._l_act)
        lf = math.log(f)
        fx, ry = self._fxl, self._ryl
        if lf >= fx[-1]:
            return ry[-1] + self._slope_hi * (lf - fx[-1])
        i = 0
        while lf > fx[i + 1]:
            i += 1
        return ry[i] + (ry[i + 1] - ry[i]) * (lf - fx[i]) / (fx[i + 1] - fx[i])

    def step(self, force_n) -> np.ndarray:
        """One step with each cell's force (N, (8,)); returns each cell's resistance (Ohm)."""
        fsr = self.soles.fsr
        fl = [max(float(v), 0.0) for v in force_n]
        loaded, k_rep, t_on = self._loaded_l, self._k_rep_l, self._t_on_l
        kp, drift = self.k_part.tolist(), self.drift.tolist()
        h = self.width / 2.0
        y = self._y
        out = [0.0] * CHANNELS
        draw = None
        for c in range(CHANNELS):
            f = fl[c]
            on = f >= fsr.actuation_n
            if on and not loaded[c]:                 # a new actuation: its own repeatability
                if draw is None:
                    draw = self._rep.standard_normal(CHANNELS).tolist()
                r = fsr.repeatability_single
                k_rep[c] = min(max(1.0 + draw[c] * r, 1.0 - 3 * r), 1.0 + 3 * r)
            loaded[c] = on
            t_on[c] = t_on[c] + self.dt_s if on else 0.0
            x = self._log_ohm1(f * kp[c] * k_rep[c])
            yc = x if y is None else min(max(y[c], x - h), x + h)
            if y is not None:
                y[c] = yc
            out[c] = math.exp(yc) * ((1.0 - drift[c] * math.log10(1.0 + t_on[c] / fsr.drift_t0_s)) if on else 1.0)
            if y is None:
                out[c] = math.exp(x)
        if y is None:
            self._y = [math.log(v) for v in out]
        self.k_rep = np.array(k_rep)
        self.loaded = np.array(loaded)
        self.loaded_s = np.array(t_on)
        return np.array(out)


class Adc:
    """The Teensy's ADC on the eight divider outputs: noise (seeded), hardware averaging, rounding."""

    def __init__(self, seed: int = DEFAULT_SEED, soles: SoleParams = SOLES):
        self.soles = soles
        self._noise = np.random.default_rng([int(seed), 0xADC])
        self.bits, self.averaging = soles.adc_bits, soles.adc_averaging

    def configure(self, bits: int, averaging: int) -> None:
        if bits not in ADC_BITS:
            raise ValueError(f"adc_bits {bits}: one of {ADC_BITS}")
        if averaging not in ADC_AVERAGING:
            raise ValueError(f"adc_averaging {averaging}: one of {ADC_AVERAGING}")
        self.bits, self.averaging = int(bits), int(averaging)

    @property
    def noise_lsb(self) -> float:
        """Noise rms of one reading, in LSB of the configured bits."""
        return self.soles.adc_noise_lsb12 * 2.0 ** (self.bits - 12) / math.sqrt(self.averaging)

    def read(self, fsr_ohm) -> np.ndarray:
        return np.array(self.read_list(fsr_ohm), dtype=np.int64)

    def read_list(self, fsr_ohm) -> list[int]:
        """The eight counts (plain ints) of the dividers on these FSR resistances (Ohm)."""
        n = 1 << self.bits
        so = self.soles
        k = so.fixed_ohm * (so.supply_v / so.adc_vref_v) * n
        sig = self.noise_lsb
        noise = self._noise.standard_normal(CHANNELS).tolist()
        out = []
        for r, e in zip(fsr_ohm.tolist() if hasattr(fsr_ohm, "tolist") else fsr_ohm, noise):
            code = math.floor(k / (r + so.fixed_ohm) + e * sig + 0.5)
            out.append(0 if code < 0 else n - 1 if code > n - 1 else int(code))
        return out


class Soles:
    """Both soles: contact loads -> cells -> FSRs -> ADC counts (channel order)."""

    def __init__(self, seed: int = DEFAULT_SEED, soles: SoleParams = SOLES, dt_s: float = 0.001):
        self.soles = soles
        self.cells = FsrCells(seed, soles, dt_s)
        self.adc = Adc(seed, soles)
        self.forces = np.zeros(CHANNELS)              # the last step's cell forces (N)
        self.ohm = np.full(CHANNELS, soles.fsr.open_ohm)
        self._plates = [_Plate(soles.cells_mm[k]) for k in (0, 1)]

    def step(self, cell_n) -> None:
        """One step with each cell's normal force (N, channel order)."""
        self.forces = np.asarray(cell_n, dtype=float)
        self.ohm = self.cells.step(self.forces)

    def step_loads(self, foot_n, foot_cop_sole_mm) -> None:
        """One step from each foot's normal force (N) and CoP in its sole frame (mm, None: no load),
        shared by its cells as distribute() does (a rigid plate on four cells; the kinematic SITL's
        synthetic soles do the same)."""
        f = [0.0] * CHANNELS
        for foot in (0, 1):
            p = foot_cop_sole_mm[foot]
            if foot_n[foot] > 0.0 and p is not None:
                f[4 * foot:4 * foot + 4] = self._plates[foot](float(foot_n[foot]), float(p[0]), float(p[1]))
        self.step(f)

    def counts(self) -> tuple[int, ...]:
        return tuple(self.adc.read_list(self.ohm))
