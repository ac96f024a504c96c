"""Sag feedback: the twin of lib/sag_ff's sag_fb_* (integer for integer; test/vectors/sag_fb_vectors.h
holds the two equal).

The sag feed-forward (marcha.optimize.sag) computes the goal offsets the servos' compliance needs at
the parameter file's slope s0. Servos softer or stiffer than that sag more or less. The firmware
reads each servo's present position round-robin (one READ a 10 ms tick at the factory return delay:
every servo every 100 ms); from these readings this estimates each leg's real compliance slope s by
a forgetting least-squares fit of the measured deflection (goal sent the tick before the read minus
the reading, joint sign) minus the law's margin part on the ramp of the modelled duty, and the goals
get gain x (s - s0) x ramp(duty) on top of the feed-forward. See lib/sag_ff/include/sag_ff.h for the
rules (sample selection, prior, bounds, fall-back) and docs/physics.md "Sag feedback".

Units as the C: duty Q15 (signed), ramp Q15, deflections AX units Q8, slopes units Q8, goals signed
bam32 (Python int).
"""
from __future__ import annotations

from dataclasses import dataclass, field

MODEL_JOINTS = 5
JOINTS = 10
LEGS = 2
TORQUE_LIMIT = 1023
FORGET_SHIFT = 6
MIN_UNITS = 2
MOVE_MAX_Q8 = 256
PRIOR_XX = 1 << 27
WILD_UNITS = 16
MISSED_MAX = 3
READ_OK, READ_MISSED, READ_ALARM = 0, 1, 2
BAM_PER_RAD = 2 ** 32 / (2 * 3.141592653589793)


def div_trunc(n: int, d: int) -> int:
    """C's integer division (toward zero)."""
    q = abs(n) // abs(d)
    return q if (n >= 0) == (d > 0) else -q


def div_round(n: int, d: int) -> int:
    """lib/sag_ff div_round: d > 0, half away from zero."""
    return (n + d // 2) // d if n >= 0 else -((-n + d // 2) // d)


@dataclass(frozen=True)
class FfConfig:
    """sag_ff_config_t: the compliance registers and the feed-forward gain."""
    margin: int = 1
    slope: int = 32
    punch: int = 32
    gain_pct: int = 100


def ramp_q15(c: FfConfig, duty_q15: int) -> int:
    a1023 = abs(int(duty_q15)) * 1023
    pt = c.punch * 32768
    if a1023 <= pt:
        return 0
    span = TORQUE_LIMIT - c.punch
    r = div_trunc(a1023 - pt, span) if span > 0 else 32768
    r = min(r, 32768)
    return -r if duty_q15 < 0 else r


def inside_q8(c: FfConfig, duty_q15: int) -> int:
    a1023 = abs(int(duty_q15)) * 1023
    if a1023 == 0:
        return 0
    pt, m = c.punch * 32768, c.margin * 256
    v = m if a1023 >= pt else div_trunc(m * a1023, pt)
    return -v if duty_q15 < 0 else v


def duty_q7(tau_nm, stall_nm: float = 1.8) -> list[int]:
    """The modelled duties the planner stores (lib/sag_ff sag_ff_offsets_duty), from torques (N m)."""
    out = []
    for t in tau_nm:
        d = float(t) / stall_nm * 128.0
        v = int(d + 0.5) if d >= 0 else -int(-d + 0.5)
        out.append(max(-127, min(127, v)))
    return out


@dataclass
class SagFb:
    """sag_fb_t and its functions (sag_fb_begin at construction)."""
    ff: FfConfig
    gain_pct: int
    s0_q8: int = 0
    slope_q8: list = field(default_factory=lambda: [0, 0])
    sxy: list = field(default_factory=lambda: [0, 0])
    sxx: list = field(default_factory=lambda: [0, 0])
    goal_bam: list = field(default_factory=lambda: [[0] * JOINTS, [0] * JOINTS])
    duty_q15: list = field(default_factory=lambda: [0] * JOINTS)
    sent: int = 0
    missed: list = field(default_factory=lambda: [0] * JOINTS)
    wild: list = field(default_factory=lambda: [0] * JOINTS)
    dropped: int = 0
    accepted: int = 0
    rejected: int = 0

    def __post_init__(self):
        self.s0_q8 = self.ff.slope * 256
        self.slope_q8 = [self.s0_q8] * LEGS

    def _lo(self) -> int:
        return div_trunc(self.s0_q8, 4)

    def _hi(self) -> int:
        return min(4 * self.s0_q8, 255 * 256)

    def _leg_reset(self, leg: int) -> None:
        self.sxy[leg] = self.sxx[leg] = 0
        self.slope_q8[leg] = self.s0_q8

    def correction_bam(self, j: int, duty_q15: int) -> int:
        if self.gain_pct == 0 or self.ff.gain_pct == 0 or not 0 <= j < JOINTS:
            return 0
        leg = j // MODEL_JOINTS
        e_q8 = div_round((self.slope_q8[leg] - self.s0_q8) * ramp_q15(self.ff, duty_q15), 32768)
        return div_round(e_q8 * 83886080 * self.ff.gain_pct * self.gain_pct, 6138 * 10000)

    def _estimate(self, leg: int) -> None:
        pxy = self.s0_q8 * (PRIOR_XX >> 15)
        v = div_trunc((self.sxy[leg] + pxy) * 32768, self.sxx[leg] + PRIOR_XX)
        self.slope_q8[leg] = max(self._lo(), min(self._hi(), v))

    def _drop(self, j: int) -> None:
        self.dropped |= 1 << j
        self._leg_reset(j // MODEL_JOINTS)

    def read(self, j: int, status: int, present_bam: int = 0) -> int:
        if self.gain_pct == 0 or not 0 <= j < JOINTS:
            return 0
        leg_mask = ((1 << MODEL_JOINTS) - 1) << (j // MODEL_JOINTS * MODEL_JOINTS)
        if self.dropped & leg_mask:
            return 0
        if status == READ_ALARM:
            self._drop(j)
            return 0
        if status != READ_OK:
            self.missed[j] += 1
            if self.missed[j] >= MISSED_MAX:
                self._drop(j)
            return 0
        self.missed[j] = 0
        if self.sent < 2:
            return 0
        d_q8 = div_trunc((self.goal_bam[0][j] - int(present_bam)) * 6138, 5 << 24)
        wild_q8 = (self.ff.margin + 4 * self.ff.slope + WILD_UNITS) * 256
        if abs(d_q8) > wild_q8:
            self.wild[j] += 1
            if self.wild[j] >= MISSED_MAX:
                self._drop(j)
            self.rejected += 1
            return 0
        self.wild[j] = 0
        leg = j // MODEL_JOINTS
        mv_q8 = div_trunc(abs(self.goal_bam[0][j] - self.goal_bam[1][j]) * 6138, 5 << 24)
        duty = self.duty_q15[j]
        x = ramp_q15(self.ff, duty)
        if mv_q8 > MOVE_MAX_Q8 or abs(x) * self.ff.slope < MIN_UNITS * 32768:
            self.rejected += 1
            return 0
        y = d_q8 - inside_q8(self.ff, duty)
        self.sxy[leg] -= div_trunc(self.sxy[leg], 1 << FORGET_SHIFT)
        self.sxx[leg] -= div_trunc(self.sxx[leg], 1 << FORGET_SHIFT)
        self.sxy[leg] += x * y
        self.sxx[leg] += x * x
        self._estimate(leg)
        self.accepted += 1
        return 1

    def sent_goals(self, goal_bam, duty_q15) -> None:
        self.goal_bam[1] = list(self.goal_bam[0])
        self.goal_bam[0] = [int(v) for v in goal_bam]
        self.duty_q15 = [int(v) for v in duty_q15]
        self.sent = min(2, self.sent + 1)


@dataclass
class SagPlay:
    """What a walk's playback needs for the feedback: the planner's modelled duty of every instant and
    joint (Q7, as lib/app stores it with the instant), the feed-forward configuration and the
    feedback gain; reads_per_tick: status READs a servo tick makes (lib/app: 1 at the factory return
    delay, round-robin over the joints from joint 0 at the walk's first tick)."""
    duty_q7: object          # (n, 10) int
    ff: FfConfig
    gain_pct: int
    reads_per_tick: int = 1


def tick_duty_q15(duty_q7, i0: int, i1: int, num: int, den: int) -> list[int]:
    """The modelled duty of a tick between instants i0 and i1 (lib/app: interpolated as the goals)."""
    out = []
    for j in range(JOINTS):
        d0, d1 = int(duty_q7[i0][j]) * 256, int(duty_q7[i1][j]) * 256
        out.append(d0 + div_trunc((d1 - d0) * int(num), int(den)))
    return out
