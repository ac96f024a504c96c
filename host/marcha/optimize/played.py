"""The figures of the trajectory the servos receive ("played trajectory").

The firmware (lib/app walk_tick) plays a walk in windows of N = samples_per_step instants: every
10 ms servo tick its goals are the linear interpolation between the two instants around the tick,
over a window's last instant into the next window's first (marcha.gait.playback, the one model of
that timing, which the physics playback shares). ``tick_trajectory`` reproduces that on the joints
(and on the planned hip), optionally rounded to the AX servo unit (300/1023 deg). The body is placed at the planned hip,
or (``place="stance"``) by the joints alone: the support sole of the sample being played on its
reference footprint (the mean of the two in double support). ``played_figures`` then takes
the multi-body ZMP of that trajectory by finite differences of the link centres at the tick
(point masses at the link centres of marcha.model.kinematics, every link's acceleration, the
links' own rotational inertia left out):

    ZMP_x = sum m_i (x_i (z_i'' + g) - z_i x_i'') / sum m_i (z_i'' + g)     (the same for y)

with the robot standing at the first pose before the walk and at the last pose after it (the
second difference at the ends uses those), and compares it with the ZMP reference and the support
polygon of the gait reference at the tick's walk time.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from marcha.gait import playback
from marcha.gait import reference as gait
from marcha.model import kinematics as kin
from marcha.model.robot import ROBOT, Robot

TICK_S = playback.TICK_S          # lib/app APP_TICK_US
UNITS_PER_DEG = 1023.0 / 300.0    # AX-18A position unit


@dataclass
class TickTrajectory:
    t: np.ndarray          # (K,) walk time of each tick, s
    q: np.ndarray          # (K, 10) rad, the goals (right q1..q5, left q1..q5)
    hip: np.ndarray        # (K, 3) mm, the planned hip at the same timing
    sample: np.ndarray     # (K,) the instant (global sample) each tick plays from


def tick_trajectory(p, q, hip, tick_s: float = TICK_S, quantize: bool = True) -> TickTrajectory:
    """The servo goals of a walk (joints (n, 10) rad per gait sample, hips (n, 3) mm) at every tick,
    as lib/app walk_tick plays them (marcha.gait.playback: windows of samples_per_step instants,
    linear interpolation between instants, across window boundaries too; ticks until the last window
    ends)."""
    q, hip = np.asarray(q, dtype=float), np.asarray(hip, dtype=float)
    tk = playback.ticks(len(q), p.samples_per_step, playback.sample_period_us(p), int(round(tick_s * 1e6)))
    qt = tk.at(q)
    if quantize:
        a = np.degrees(qt) * UNITS_PER_DEG
        qt = np.radians(np.sign(a) * np.floor(np.abs(a) + 0.5) / UNITS_PER_DEG)
    return TickTrajectory(tk.t, qt, tk.at(hip), tk.i0)


def multibody_zmp(centres: np.ndarray, masses: np.ndarray, h: float, g_mm_s2: float = ROBOT.g_mm_s2) -> np.ndarray:
    """ZMP (K, 2) mm of point masses at centres (K, L, 3) mm sampled every h s, the accelerations
    by the central second difference, the first and the last row held before and after."""
    x = np.concatenate([centres[:1], centres, centres[-1:]], 0)
    acc = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / (h * h)
    c = centres
    den = (masses[None, :] * (acc[..., 2] + g_mm_s2)).sum(1)
    zx = (masses[None, :] * (c[..., 0] * (acc[..., 2] + g_mm_s2) - c[..., 2] * acc[..., 0])).sum(1) / den
    zy = (masses[None, :] * (c[..., 1] * (acc[..., 2] + g_mm_s2) - c[..., 2] * acc[..., 1])).sum(1) / den
    return np.stack([zx, zy], 1)


@dataclass
class PlayedFigures:
    t: np.ndarray
    zmp: np.ndarray        # (K, 2) multi-body ZMP of the played trajectory, mm
    zmp_ref: np.ndarray    # (K, 2) the ZMP reference at the tick's walk time
    error: np.ndarray      # (K,) mm
    margin: np.ndarray     # (K,) signed distance to the support polygon's edges, > 0 inside, mm

    def summary(self) -> dict:
        return {"ticks": len(self.t), "zmp_mean_mm": float(self.error.mean()), "zmp_max_mm": float(self.error.max()),
                "inside_pct": float((self.margin > 0).mean() * 100.0), "margin_min_mm": float(self.margin.min())}


def polygon_margin(poly: np.ndarray, pt) -> float:
    """Signed distance (mm) from pt to the edges of a CCW convex polygon: > 0 inside."""
    e = np.roll(poly, -1, axis=0) - poly
    nrm = np.stack([-e[:, 1], e[:, 0]], 1) / np.hypot(e[:, 0], e[:, 1])[:, None]
    return float(((np.asarray(pt) - poly) * nrm).sum(1).min())


def stance_hips(ref: gait.GaitRef, tt: TickTrajectory, robot: Robot = ROBOT) -> np.ndarray:
    """Where the played joints put the hip: the support sole (of the sample being played) on its
    reference footprint; in double support the mean of what the two soles give."""
    out = np.empty_like(tt.hip)
    for k, s in enumerate(tt.sample):
        sup = int(ref.support[s])
        sides = [side for side, bit in ((kin.RIGHT, gait.SUPPORT_RIGHT), (kin.LEFT, gait.SUPPORT_LEFT)) if sup & bit]
        qs = (tt.q[k, :5], tt.q[k, 5:])
        out[k] = np.mean([ref.foot[s, side] - kin.sole_point(side, qs[side], (0.0, 0.0, 0.0), robot)
                          for side in sides], axis=0)
    return out


def played_figures(ref: gait.GaitRef, q, hip, tick_s: float = TICK_S, quantize: bool = False,
                   place: str = "planned", robot: Robot = ROBOT) -> PlayedFigures:
    """The played trajectory's multi-body ZMP, its error against the ZMP reference, and its margin in
    the support polygon of the sample being played, at every servo tick. place: how the body is put
    in the world — "stance" (default: the joints alone, the support sole on its footprint, as the
    servos' goals put it) or "planned" (default: at the planned hip). quantize: the goals rounded
    to the servo unit first. Defaults measured on the default walk (docs/optimizer.md "Played
    trajectory"): the second difference at 10 ms turns the 0.29 deg unit into ZMP noise (IK walk,
    planned placement: 11.2 -> 14.4 mm mean; stance placement: 11.2 -> 102 mm) that the servos'
    own response filters, and stance placement of a pose whose soles miss their footprints (the
    unoptimized reference, 23 mm) jumps at every support change (2,395 mm max), so the default is
    the unquantized goals at the planned hip; both switches stay for the comparison."""
    tt = tick_trajectory(ref.params, q, hip, tick_s, quantize)
    if place == "stance":
        tt.hip = stance_hips(ref, tt, robot)
    elif place != "planned":
        raise ValueError(f"place {place!r}: 'stance' or 'planned'")
    centres = np.array([kin.link_centres(tt.q[k, :5], tt.q[k, 5:], tt.hip[k], robot) for k in range(len(tt.t))])
    zmp = multibody_zmp(centres, kin.link_masses(robot), tick_s, robot.g_mm_s2)
    zr = np.stack([np.interp(tt.t, ref.t, ref.zmp[:, c]) for c in (0, 1)], 1)
    margin = np.array([polygon_margin(ref.poly[s], z) for s, z in zip(tt.sample, zmp)])
    return PlayedFigures(tt.t, zmp, zr, np.linalg.norm(zmp - zr, axis=1), margin)


def format_played(s: dict) -> str:
    return (f"  ZMP error:     mean {s['zmp_mean_mm']:6.2f} mm, max {s['zmp_max_mm']:6.2f} mm\n"
            f"  ZMP inside the support polygon: {s['inside_pct']:5.1f} % of {s['ticks']} servo ticks, "
            f"smallest margin {s['margin_min_mm']:6.2f} mm")
