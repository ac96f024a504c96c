"""What a walk log's records say the robot was sent and measured: the support polygon of every
logged instant (from the gait reference of the walk's parameters), the ZMP of the trajectory the
servos played (point mass or multi-body, tick by tick) and, with protocol 6's state estimate, the
measured ZMP and attitude. The log itself (the CSV, read and written) is marcha.device.logs; the
summary figures and plots are marcha.device.log_report.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from marcha.device.logs import EST_ATTITUDE, EST_LEFT, EST_ZMP, JOINTS, WalkLog, gait_from_log


# ---------------------------------------------------------------- the logged instants' support polygons
def polygons_for_log(log: WalkLog) -> list[np.ndarray] | None:
    """Support polygon (vertices, mm) of every logged instant, from the gait reference
    (marcha.gait.reference) for the walk's parameters; None when the reference or the parameters are
    unavailable.

    Record `index` i is the played sample i * log_every of the reference grid; a record whose
    ZMP reference is not that sample's (more than 0.5 mm off) takes the polygon of the nearest
    sample by ZMP reference instead, so a firmware with another instant numbering still plots.
    """
    gp = gait_from_log(log)
    if gp is None or not len(log):
        return None
    try:
        from marcha.gait import reference as gait
        ref = gait.reference(gp)
    except Exception:                    # the reference module is missing or cannot plan it
        return None
    every = int(log.meta.get("log_every", "1") or 1)
    zr = np.stack([log.mm("zmp_ref_x_um"), log.mm("zmp_ref_y_um")], axis=1)
    out = []
    for i, z in zip(log.columns["index"], zr):
        n = int(i) * every
        if not (0 <= n < len(ref) and np.hypot(*(ref.zmp[n] - z)) <= 0.5):
            n = int(np.argmin(np.hypot(*(ref.zmp - z).T)))
        out.append(np.asarray(ref.poly[n], dtype=float))
    return out


# ---------------------------------------------------------------- support polygons
def inside_convex(points: np.ndarray, polygons: list[np.ndarray], tol_mm: float = 1e-6) -> np.ndarray:
    """For each point (N,2) whether it lies inside (or on) its convex polygon (vertices (m,2), any order)."""
    out = np.zeros(len(points), dtype=bool)
    for i, (p, poly) in enumerate(zip(points, polygons)):
        if poly is None or len(poly) < 3:
            continue
        c = poly.mean(axis=0)
        ang = np.arctan2(poly[:, 1] - c[1], poly[:, 0] - c[0])
        v = poly[np.argsort(ang)]                      # counter-clockwise
        e = np.roll(v, -1, axis=0) - v
        r = p - v
        cross = e[:, 0] * r[:, 1] - e[:, 1] * r[:,0]
        out[i] = bool(np.all(cross >= -tol_mm * np.hypot(e[:, 0], e[:, 1])))
    return out


# ---------------------------------------------------------------- the played trajectory's ZMP
PLAYED_FROM = ("the logged instants' CoMs interpolated to the servo ticks as the firmware plays its goals "
               "(marcha.gait.playback), second differences at the ticks (none across a gap in the record "
               "index), point mass at the CoM: ZMP = CoM - z CoM'' / (g + z'')")


PLAYED_FROM_MULTI = ("the logged instants' joint angles (LOG.q_bam16) and hips (the logged CoM minus the CoM "
                     "of the joints' pose about the hip) interpolated to the servo ticks as the firmware plays "
                     "its goals (marcha.gait.playback), the link centres of marcha.model.kinematics at every "
                     "tick, their second differences (none across a gap in the record index), the multi-body "
                     "ZMP of marcha.optimize.played")


PLANNED_LABEL = "planned acceleration (the optimizer's criterion)"


BODIES = ("multi-body", "point mass")


@dataclass
class PlayedZmp:
    """The ZMP of the trajectory the servos were sent, at every servo tick the log covers."""
    t_s: np.ndarray          # (K,) device time of the tick, s
    com: np.ndarray          # (K, 3) played CoM at the tick, mm
    zmp: np.ndarray          # (K, 2) mm; NaN where a second difference would span a gap
    zmp_ref: np.ndarray      # (K, 2) the ZMP reference at the tick (the records' interpolated), mm
    row: np.ndarray          # (K,) the log row of the instant being played at the tick
    margin: np.ndarray | None  # (K,) signed distance to the support polygon's edges, > 0 inside, mm
    runs: int                # runs of consecutive records (1 + the gaps)
    tick_us: int
    body: str = "point mass"   # "multi-body" (the link centres) or "point mass" (the CoM)

    @property
    def valid(self) -> np.ndarray:
        return np.isfinite(self.zmp[:, 0])

    @property
    def error(self) -> np.ndarray:
        return np.linalg.norm(self.zmp - self.zmp_ref, axis=1)


def polygon_margin(poly: np.ndarray, pt) -> float:
    """Signed distance (mm) from pt to the edges of a convex polygon (vertices in any order): > 0 inside."""
    c = poly.mean(axis=0)
    v = poly[np.argsort(np.arctan2(poly[:, 1] - c[1], poly[:, 0] - c[0]))]      # counter-clockwise
    e = np.roll(v, -1, axis=0) - v
    r = np.asarray(pt, dtype=float) - v
    return float(((e[:, 0] * r[:, 1] - e[:, 1] * r[:, 0]) / np.hypot(e[:, 0], e[:, 1])).min())


def tick_us_of(log: WalkLog) -> int:
    """The servo tick of the log's device (its `tick_hz` metadata), else lib/app's 10 ms."""
    from marcha.gait import playback
    try:
        hz = float(log.meta.get("tick_hz", "") or 0)
    except ValueError:
        hz = 0.0
    return int(round(1e6 / hz)) if hz > 0 else playback.TICK_US


def com_mm(log: WalkLog) -> np.ndarray:
    return np.stack([log.mm("com_x_um"), log.mm("com_y_um"), log.mm("com_z_um")], axis=1)


def hips_mm(log: WalkLog, q_rad: np.ndarray | None = None) -> np.ndarray | None:
    """The planned hip (n, 3) mm of every record: its CoM (the planned pose's, LOG.com_*) minus the
    CoM of its joints' pose about the hip (marcha.model.kinematics: the links hang from the hip
    without rotation, so the CoM moves with the hip one to one). q_rad: the planned angles (n, 10)
    when they are not the logged ones (the sag feed-forward taken off); None without angles."""
    from marcha.model import kinematics as kin
    q = log.angles_rad() if q_rad is None else np.asarray(q_rad, dtype=float)
    if q is None or not all(f"com_{a}_um" in log.columns for a in "xyz"):
        return None
    rel = np.array([kin.com(qi[:5], qi[5:]) for qi in q]) if len(q) else np.zeros((0, 3))
    return com_mm(log) - rel


def played_zmp(log: WalkLog, polygons: list[np.ndarray] | None = None, tick_us: int | None = None,
               g_mm_s2: float | None = None, body: str = "multi-body", q_rad: np.ndarray | None = None
               ) -> PlayedZmp | None:
    """The ZMP of the played trajectory from the log (None: fewer than 2 records, or what the body
    needs is not logged: the CoM for either, the joint angles for the multi-body one).

    The firmware sends the servos, every tick, the linear interpolation between the two planned
    instants around it (marcha.gait.playback); each LOG record carries its instant's time, its
    joint angles and the CoM of its pose. body "multi-body" (default): the records' joint angles
    (q_rad instead when given: the planned angles with the sag feed-forward taken off) and hips
    (hips_mm) interpolated at the tick times (ticks from the first record's time on, every
    tick_us), the link centres at every tick and the multi-body ZMP of their central second
    differences (marcha.optimize.played.multibody_zmp's formula: point masses at the link centres,
    the links' rotational inertia left out). body "point mass": the records' CoMs interpolated at
    the ticks, ZMP = CoM - z CoM'' / (g + z''). A run of records that starts at index 0 has the
    robot standing at the first pose before it, a log that ends 'walk done' holds the last pose
    after the last instant's period (as marcha.optimize.played does); at a gap in the record index
    (lost or dropped records) the played trajectory is unknown: no tick inside the gap, and no
    second difference across it (the ticks next to it get NaN). With log_every > 1 the poses
    between the logged instants are interpolated over the logged ones."""
    from marcha.model import kinematics as kin
    from marcha.model.robot import ROBOT
    if body not in BODIES:
        raise ValueError(f"body {body!r}: one of {', '.join(BODIES)}")
    n = len(log)
    if n < 2 or not all(f"com_{a}_um" in log.columns for a in "xyz"):
        return None
    com = com_mm(log)
    if body == "multi-body":
        q = log.angles_rad() if q_rad is None else np.asarray(q_rad, dtype=float)
        if q is None:
            return None
        if q.shape != (n, JOINTS):
            raise ValueError(f"q_rad: shape {q.shape}, the log has {n} records of {JOINTS} joints")
        values = np.concatenate([q, hips_mm(log, q)], axis=1)            # (n, 13): what is interpolated
        masses = kin.link_masses(ROBOT)

        def centres(v):
            return np.array([kin.link_centres(r[:5], r[5:10], r[10:], ROBOT) for r in v]).reshape(len(v), -1, 3)
    else:
        values, masses = com, np.array([1.0])

        def centres(v):
            return v[:, None, :]
    g = ROBOT.g_mm_s2 if g_mm_s2 is None else float(g_mm_s2)
    h_us = int(tick_us or tick_us_of(log))
    h = h_us / 1e6
    t = log.columns["time_us"].astype(np.int64)
    idx = log.columns["index"].astype(np.int64)
    zr = np.stack([log.mm("zmp_ref_x_um"), log.mm("zmp_ref_y_um")], axis=1)
    cut = np.flatnonzero((np.diff(idx) != 1) | (np.diff(t) <= 0)) + 1
    bounds = list(zip(np.r_[0, cut], np.r_[cut, n]))
    spacing = np.diff(t)
    spacing = spacing[np.diff(idx) == 1]
    period = int(np.median(spacing[spacing > 0])) if np.any(spacing > 0) else h_us
    internal_missing = int(np.sum(np.maximum(np.diff(idx) - 1, 0)))
    complete = bool(log.end and log.end.startswith("walk done")) and log.records()["lost"] <= internal_missing
    parts = []
    for k, (a, b) in enumerate(bounds):
        tt, vv = t[a:b], values[a:b]
        last = k == len(bounds) - 1
        m0 = -(-(int(tt[0]) - int(t[0])) // h_us)
        end_us = int(tt[-1]) + period if last and complete else int(tt[-1]) + 1     # ticks before end_us
        m1 = -(-(end_us - int(t[0])) // h_us)
        tk = int(t[0]) + np.arange(m0, m1, dtype=np.int64) * h_us
        if len(tk) == 0:
            continue
        pts = centres(np.stack([np.interp(tk, tt, vv[:, j]) for j in range(vv.shape[1])], axis=1))   # (K, L, 3)
        before = pts[:1] if (k == 0 and idx[0] == 0) else np.full_like(pts[:1], np.nan)
        after = pts[-1:] if (last and complete) else np.full_like(pts[:1], np.nan)
        x = np.concatenate([before, pts, after], axis=0)
        acc = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / (h * h)
        w = masses[None, :] * (acc[..., 2] + g)
        den = w.sum(1)
        z = np.stack([(w * pts[..., 0] - masses[None, :] * pts[..., 2] * acc[..., 0]).sum(1) / den,
                      (w * pts[..., 1] - masses[None, :] * pts[..., 2] * acc[..., 1]).sum(1) / den], axis=1)
        c = (masses[None, :, None] * pts).sum(1) / masses.sum()
        ref = np.stack([np.interp(tk, tt, zr[a:b, j]) for j in range(2)], axis=1)
        row = a + np.searchsorted(tt, tk, side="right") - 1
        parts.append((tk, c, z, ref, row))
    tk, c, z, ref, row = (np.concatenate([p[i] for p in parts]) for i in range(5))
    margin = None
    if polygons is not None:
        margin = np.array([polygon_margin(polygons[r], p) if polygons[r] is not None and len(polygons[r]) >= 3
                           and np.isfinite(p[0]) else np.nan for r, p in zip(row, z)])
    return PlayedZmp(tk / 1e6, c, z, ref, row, margin, len(bounds), h_us, body)


# ---------------------------------------------------------------- the measured state (protocol 6)
MEASURED_FROM = ("both soles' CoPs weighted by their forces (LOG.zmp_meas_*: level frame, relative to the "
                 "support foot's sole point), placed at that foot's planned sole point (the logged joint angles "
                 "at the hip the logged CoM gives)")


def has_estimate(log: WalkLog) -> bool:
    return all(c in log.columns for c in ("est_flags", "zmp_meas_x_um", "zmp_meas_y_um", "roll_bam16", "pitch_bam16"))


def planned_soles_mm(log: WalkLog, q_rad: np.ndarray | None = None) -> np.ndarray | None:
    """Each record's planned sole points (n, 2 feet, 3) mm in the plan's frame: the planned hip
    (hips_mm) plus the soles of the planned joint angles (q_rad, else the logged ones); None
    without angles or CoM."""
    from marcha.model import kinematics as kin
    q = log.angles_rad() if q_rad is None else np.asarray(q_rad, dtype=float)
    hip = hips_mm(log, q)
    if q is None or hip is None:
        return None
    rel = np.array([[kin.sole_point(s, qi[5 * s:5 * s + 5]) for s in kin.SIDES] for qi in q]).reshape(len(q), 2, 3)
    return hip[:, None, :] + rel


def measured_zmp(log: WalkLog, q_rad: np.ndarray | None = None) -> np.ndarray | None:
    """The measured ZMP of every record (n, 2) mm in the plan's frame (NaN where the record's
    est_flags say it is not valid): MEASURED_FROM. None for a log without the estimate or angles."""
    if not has_estimate(log):
        return None
    soles = planned_soles_mm(log, q_rad)
    if soles is None:
        return None
    f = log.columns["est_flags"]
    sup = ((f & EST_LEFT) != 0).astype(int)
    base = soles[np.arange(len(log)), sup, :2]
    z = base + np.stack([log.mm("zmp_meas_x_um"), log.mm("zmp_meas_y_um")], axis=1)
    z[(f & EST_ZMP) == 0] = np.nan
    return z


def attitude_deg(log: WalkLog) -> np.ndarray:
    """(n, 2) roll, pitch (deg) of the records, NaN where the attitude is not valid."""
    a = np.stack([log.columns["roll_bam16"], log.columns["pitch_bam16"]], axis=1).astype(float) * 360.0 / 65536.0
    a[(log.columns["est_flags"] & EST_ATTITUDE) == 0] = np.nan
    return a
