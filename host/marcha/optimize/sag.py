"""Sag feed-forward: the goals that make compliant AX-18A servos end up at the planned joint angles.

An AX-18A holds a load only with a position error: its duty (share of the stall torque) is 0 inside
the compliance margin and ramps from the punch to full duty over the compliance slope (e-manual,
control table 26..29 and 48; marcha.physics.servo is the same law forward). Under the robot's weight
the support leg's joints therefore sag by ``error = law^-1(torque / stall)`` and a moving joint lags
by the back-EMF share of its speed. This module computes, for each planned instant,

1. the joint torques of a static model of the planned pose: every leg joint carries the gravity of
   the links below it and, for a foot on the floor, its share of the robot's weight at the centre of
   pressure, taken as the CoM over the floor (static), clamped into the support foot's sole in single
   support, or, in double support, split between the feet by where it lies along the line between
   their sole points (each share at its sole point, offset across that line as the CoM is). The
   planned motion's accelerations and the back-EMF lag of a moving servo are left out: a first model
   that needs nothing but the instant itself (the firmware computes it instant by instant);
2. the duty each servo needs, ``tau / stall``;
3. the position error that gives that duty in the compliance law at the chosen margin, slope and
   punch (the law's inverse; inside the punch the error grows linearly to the margin),

and adds ``gain x`` that error to the planned joint angle. The firmware (lib/app) plays goals the
same way; `marcha optimize` writes the compensated goals.

Units: mm, s, rad; torques N m; errors in AX position units (300/1023 deg).
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass

import numpy as np

from marcha.gait import reference as gait
from marcha.model import kinematics as kin
from marcha.model.robot import ROBOT, Robot, robot_toml_text

UNITS_PER_RAD = 1023.0 / 300.0 * 180.0 / math.pi


@dataclass(frozen=True)
class Compliance:
    """The servos' compliance registers (every leg servo alike, CW = CCW) and the motor line."""
    margin: int = 1               # units
    slope: int = 32               # units (one of 2, 4, ..., 128)
    punch: int = 32               # of 1023
    torque_limit: int = 1023      # of 1023
    stall_torque_nm: float = 1.8
    no_load_speed_rad_s: float = 97.0 * 2.0 * math.pi / 60.0

    @property
    def back_emf_nms(self) -> float:
        return self.stall_torque_nm / self.no_load_speed_rad_s

    @property
    def stiffness_nm_per_unit(self) -> float:
        """Torque per unit of error beyond the margin, inside the slope."""
        return self.stall_torque_nm * (self.torque_limit - self.punch) / 1023.0 / self.slope


def compliance_of(app: dict | None = None, robot_text: str | None = None) -> Compliance:
    """The compliance of a parameter file's [app] table (servo_margin, servo_slope, servo_punch;
    None: the defaults) with the motor of robot.toml [servo_model]."""
    s = tomllib.loads(robot_text if robot_text is not None else robot_toml_text())["servo_model"]
    app = app or {}
    return Compliance(margin=int(app.get("servo_margin", 1)), slope=int(app.get("servo_slope", 32)),
                      punch=int(app.get("servo_punch", 32)), torque_limit=int(s["factory"]["torque_limit"]),
                      stall_torque_nm=float(s["stall_torque_nm"]),
                      no_load_speed_rad_s=float(s["no_load_speed_rpm"]) * 2.0 * math.pi / 60.0)


def error_units(duty, c: Compliance) -> np.ndarray:
    """Signed position error (units, goal - position) at which the compliance law gives this signed
    duty (-1..1): the law's inverse. |duty| at or beyond the torque limit gives margin + slope."""
    d = np.asarray(duty, dtype=float)
    a = np.abs(d)
    p, tl = c.punch / 1023.0, c.torque_limit / 1023.0
    inside = c.margin * (np.minimum(a / p, 1.0) if p > 0 else (a > 0).astype(float))
    ramp = c.slope * np.clip((a - p) / max(tl - p, 1e-9), 0.0, 1.0)
    return np.copysign(inside + ramp, d)


# ---------------------------------------------------------------- the model's joint torques
def _joint_rows(robot: Robot) -> list[int]:
    """1-based DH row index of each joint 1..5."""
    return [next(i + 1 for i, r in enumerate(robot.rows) if r.joint == j) for j in range(1, 6)]


def leg_torques(side: int, q, hip, cop_force, robot: Robot = ROBOT, g_m_s2: float | None = None) -> np.ndarray:
    """Torques (N m, joint sign: positive turns q up) the five joints of one leg must apply to hold the
    links below them against gravity and, when cop_force = (point mm, force N) is given, the floor's
    force on the foot at that point."""
    g = (robot.g_mm_s2 if g_m_s2 is None else g_m_s2 * 1000.0) / 1000.0
    f = kin.leg_frames(side, q, hip, robot)
    rows = _joint_rows(robot)
    centres, masses, after = [], [], []
    for link in robot.links:
        off = link.offset_mm if side == kin.RIGHT else kin.mirror_y(link.offset_mm)
        centres.append((f[link.after_row] @ np.append(off, 1.0))[:3])
        masses.append(link.mass_g / 1000.0)
        after.append(link.after_row)
    out = np.zeros(5)
    for j in range(5):
        axis, p = f[rows[j] - 1][:3, 2], f[rows[j] - 1][:3, 3]
        m_ext = np.zeros(3)
        for c, m, a in zip(centres, masses, after):
            if a >= rows[j]:
                m_ext += np.cross((c - p) / 1000.0, np.array([0.0, 0.0, -m * g]))
        if cop_force is not None:
            pt, force = cop_force
            m_ext += np.cross((np.asarray(pt, dtype=float) - p) / 1000.0, force)
        out[j] = -float(axis @ m_ext)
    return out


def _clamp_to_sole(pt, sole_pt, robot: Robot) -> np.ndarray:
    """A floor point clamped into the sole rectangle around a sole point (feet along x)."""
    hx, hy = robot.sole_length_mm / 2.0, robot.sole_width_mm / 2.0
    return np.array([np.clip(pt[0], sole_pt[0] - hx, sole_pt[0] + hx), np.clip(pt[1], sole_pt[1] - hy, sole_pt[1] + hy),
                     sole_pt[2]])


def planned_torques(q, hip, support, robot: Robot = ROBOT) -> np.ndarray:
    """Joint torques (n, 10) N m of the planned instants (q (n, 10) rad, right q1..q5 then left; hip
    (n, 3) mm; support (n,) gait.SUPPORT_*) in the static model of the module docstring."""
    q = np.asarray(q, dtype=float)
    hip = np.asarray(hip, dtype=float)
    weight = np.array([0.0, 0.0, robot.total_mass_g / 1000.0 * robot.g_mm_s2 / 1000.0])     # N
    out = np.zeros((len(q), 10))
    for i in range(len(q)):
        qr, ql = q[i, :5], q[i, 5:]
        soles = [kin.sole_point(kin.RIGHT, qr, hip[i], robot), kin.sole_point(kin.LEFT, ql, hip[i], robot)]
        cop = kin.com(qr, ql, hip[i], robot)[:2]          # static: the CoM over the floor
        loads = [None, None]
        sup = int(support[i])
        if sup in (gait.SUPPORT_RIGHT, gait.SUPPORT_LEFT):
            s = kin.RIGHT if sup == gait.SUPPORT_RIGHT else kin.LEFT
            loads[s] = (_clamp_to_sole(cop, soles[s], robot), weight)
        else:
            d = soles[kin.LEFT][:2] - soles[kin.RIGHT][:2]
            lam = float(np.clip((cop - soles[kin.RIGHT][:2]) @ d / max(float(d @ d), 1e-9), 0.0, 1.0))
            off = np.append(cop - (soles[kin.RIGHT][:2] + lam * d), 0.0)   # the CoP across the line of the feet
            for s, share in ((kin.RIGHT, 1.0 - lam), (kin.LEFT, lam)):
                if share > 0.0:
                    loads[s] = (_clamp_to_sole(soles[s] + off, soles[s], robot), share * weight)
        for s, qs in ((kin.RIGHT, qr), (kin.LEFT, ql)):
            out[i, 5 * s:5 * s + 5] = leg_torques(s, qs, hip[i], loads[s], robot)
    return out


def compensation(q, hip, support, c: Compliance, robot: Robot = ROBOT) -> np.ndarray:
    """The joint-angle offsets (n, 10) rad that put the servos' compliance errors on the plan:
    law^-1(tau / stall), in rad."""
    duty = np.clip(planned_torques(q, hip, support, robot) / c.stall_torque_nm, -1.0, 1.0)
    return error_units(duty, c) / UNITS_PER_RAD


def compensate(ref: gait.GaitRef, q, hip, app: dict | None = None, gain: float | None = None) -> np.ndarray:
    """The goals (n, 10) rad of planned joints q (n, 10) at hips (n, 3) on the grid of ref: q plus
    gain x the compensation (gain: the [app] table's sag_ff / 100 unless given; 0: q unchanged)."""
    app = app or {}
    gain = float(app.get("sag_ff", 0)) / 100.0 if gain is None else float(gain)
    q = np.asarray(q, dtype=float)
    if gain == 0.0:
        return q.copy()
    return q + gain * compensation(q, hip, ref.support, compliance_of(app))


FEEDBACK_JOINTS = (0, 2, 5, 7)   # right q1, q3, left q1, q3: lib/app APP_SAG_JOINT


def feedback_inputs(ref: gait.GaitRef, q, hip, app: dict | None = None):
    """The sag feedback's playback inputs (marcha.gait.sag_fb.SagPlay) of planned joints q (n, 10) rad
    (before the feed-forward) at hips (n, 3) mm: the modelled duty of every instant at the hip roll and knee joints (the others 0), as the
    planner stores it; None when [app] sag_fb or sag_ff is 0 (the feedback is off)."""
    from marcha.gait import sag_fb
    app = app or {}
    fb, ff = int(app.get("sag_fb", 0)), int(app.get("sag_ff", 0))
    if fb == 0 or ff == 0:
        return None
    c = compliance_of(app)
    tau = planned_torques(q, hip, ref.support)
    duty = np.array([sag_fb.duty_q7(row, c.stall_torque_nm) for row in tau], dtype=np.int64)
    # lib/app keeps those of each leg's hip roll and knee (APP_SAG_JOINT); the others are 0
    keep = np.zeros(10, dtype=bool)
    keep[list(FEEDBACK_JOINTS)] = True
    duty[:, ~keep] = 0
    return sag_fb.SagPlay(duty, sag_fb.FfConfig(c.margin, c.slope, c.punch, ff), fb)
