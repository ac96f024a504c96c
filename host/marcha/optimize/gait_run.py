"""The per-instant GA over a whole gait and its figures (`marcha optimize`): the support polygon's
margin, the run (optimize_gait, GaitRun), a trajectory's ZMP, foot, tilt and joint-step figures
(pose_terms, summary, format_summary), a parameter file's references (load_gait_refs) and the whole
report (optimize_report: the played-consistent hip of marcha.optimize.consistent, the GA, the
smoothed joints)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marcha.gait import params
from marcha.gait.polygon import convex_hull
from marcha.model.robot import ROBOT, Robot
from marcha.optimize.ga_setup import GaFixed, HIP_X, ga_fixed
from marcha.optimize.instants import InstantRef
from marcha.optimize.ga_fitness import leg_angles, pose_batch
from marcha.optimize.ga import replan
from marcha.optimize.ga_smooth import smooth_joints


# ---------------------------------------------------------------- support polygon
def sole_corners(centre, yaw: float = 0.0, robot: Robot = ROBOT) -> np.ndarray:
    """The 4 floor corners (x, y) of a sole rectangle centred on a sole point, mm."""
    hl, hw = robot.sole_length_mm / 2.0, robot.sole_width_mm / 2.0
    c, s = math.cos(yaw), math.sin(yaw)
    pts = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
    return np.asarray(centre)[:2] + pts @ np.array([[c, s], [-s, c]])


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
