"""The walking figures of a physics playback (marcha.physics.walk.play): forward travel, drift,
torso angles, slip, CoP against the ZMP reference, swing clearance, torques; their text, markdown
table and CSV; the plots (CoP on the floor with the loaded soles, torso angles, swing heights) and
the GIF of the frames.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from marcha.gait import polygon
from marcha.gait import reference as gait
from marcha.model import kinematics as kin
from marcha.model.robot import ROBOT
from marcha.physics.walk import Playback
from marcha.physics.world import N_JOINTS

LOADED_N = 0.5            # a sole carries load above this normal force (N)
EDGE_MM = 2.0             # the CoP is "at an edge" within this of the support polygon's boundary


def _hull_distance(pt, poly: np.ndarray) -> float:
    """Signed distance (mm) of a point to a convex CCW polygon's boundary: > 0 inside."""
    d = np.inf
    m = len(poly)
    for i in range(m):
        a, b = poly[i], poly[(i + 1) % m]
        e = b - a
        n = np.hypot(*e)
        if n < 1e-12:
            continue
        d = min(d, (e[0] * (pt[1] - a[1]) - e[1] * (pt[0] - a[0])) / n)
    return float(d)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index ranges where mask is True."""
    out, start = [], None
    for i, v in enumerate(mask):
        if v and start is None:
            start = i
        elif not v and start is not None:
            out.append((start, i))
            start = None
    if start is not None:
        out.append((start, len(mask)))
    return out


def metrics(pb: Playback) -> dict:
    """The walking figures of a playback (mm, deg, s, N m)."""
    r, traj = pb.rec, pb.traj
    ref = traj.ref
    t = r["t"]
    walk = t >= 0.0
    i0 = int(np.argmax(walk))
    weight_n = (ROBOT.total_mass_g / 1000.0) * ROBOT.g_mm_s2 / 1000.0
    out: dict = {"case": pb.variant.name, "trajectory": traj.label}
    out["fell"] = pb.fell_at_s is not None
    out["fell_at_s"] = pb.fell_at_s
    steps_done = None
    if pb.fell_at_s is not None:
        ti = max(0.0, pb.fell_at_s)
        ks = ref.step[min(len(ref.t) - 1, int(np.searchsorted(ref.t - ref.t[0], ti)))]
        steps_done = int(max(0, ks))
    out["fell_after_steps"] = steps_done
    planned_dx = float(traj.hip[-1, 0] - traj.hip[0, 0])
    planned_dy = float(traj.hip[-1, 1] - traj.hip[0, 1])
    hip = r["hip"]
    out["planned_forward_mm"] = planned_dx
    out["forward_mm"] = float(hip[-1, 0] - hip[i0 - 1 if i0 > 0 else 0, 0])
    out["lateral_drift_mm"] = float(hip[-1, 1] - hip[i0 - 1 if i0 > 0 else 0, 1] - planned_dy)
    rpy = np.degrees(r["rpy"])
    yaw0 = rpy[i0 - 1 if i0 > 0 else 0, 2]
    out["heading_change_deg"] = float(rpy[-1, 2] - yaw0)
    out["max_abs_heading_deg"] = float(np.abs(rpy[walk, 2] - yaw0).max()) if walk.any() else 0.0
    out["max_roll_deg"] = float(np.abs(rpy[walk, 0]).max()) if walk.any() else 0.0
    out["max_pitch_deg"] = float(np.abs(rpy[walk, 1]).max()) if walk.any() else 0.0
    # reference quantities at the ticks (walk time)
    tr = ref.t - ref.t[0]
    tw = np.clip(t, 0.0, tr[-1])
    idx = np.clip(np.searchsorted(tr, tw, side="right") - 1, 0, len(tr) - 1)
    zmp_ref = np.stack([np.interp(tw, tr, ref.zmp[:, c]) for c in (0, 1)], 1)
    cop = r["cop"]
    ok = walk & np.isfinite(cop[:, 0])
    err = np.hypot(*(cop[ok] - zmp_ref[ok]).T) if ok.any() else np.array([np.nan])
    out["cop_err_mean_mm"] = float(err.mean())
    out["cop_err_max_mm"] = float(err.max())
    # CoP at an edge of the polygon of the loaded soles
    at_edge = []
    for k in np.nonzero(ok)[0]:
        loaded = r["sole_n"][k] > LOADED_N
        if not loaded.any():
            continue
        pts = r["sole_poly"][k][loaded].reshape(-1, 2)
        poly = polygon.convex_hull(pts)
        at_edge.append(_hull_distance(cop[k], poly) < EDGE_MM)
    out["cop_at_edge_pct"] = float(100.0 * np.mean(at_edge)) if at_edge else float("nan")
    # foot slip: horizontal travel of a sole while it carries load (20 % of the weight)
    slip = 0.0
    for s in (0, 1):
        for a, b in _runs(walk & (r["sole_n"][:, s] > 0.2 * weight_n)):
            p = r["sole"][a:b, s, :2]
            slip = max(slip, float(np.hypot(*(p - p[0]).T).max()))
    out["max_slip_mm"] = slip
    # swing phases of the reference: clearance and contact of the swing sole
    planned, achieved, lift, dragging, commanded = [], [], [], [], []
    single = walk & (ref.phase[idx] == gait.PHASE_SINGLE)
    for a, b in _runs(single):
        sup = ref.support[idx[a]]
        sw = kin.LEFT if sup == gait.SUPPORT_RIGHT else kin.RIGHT
        planned.append(float(ref.foot[idx[a]:idx[b - 1] + 1, sw, 2].max()))
        achieved.append(float(r["sole_low"][a:b, sw].max()))
        lift.append(float(r["sole"][a:b, sw, 2].max()))
        st = 1 - sw
        h = [kin.sole_point(sw, traj.q[i, 5 * sw:5 * sw + 5])[2] - kin.sole_point(st, traj.q[i, 5 * st:5 * st + 5])[2]
             for i in range(idx[a], idx[b - 1] + 1)]
        commanded.append(float(max(h)))
        dragging.append(r["sole_n"][a:b, sw] > LOADED_N)
    out["swing_lift_mm"] = float(np.mean(lift)) if lift else float("nan")
    out["swing_commanded_mm"] = float(np.mean(commanded)) if commanded else float("nan")
    out["swing_planned_mm"] = float(np.mean(planned)) if planned else float("nan")
    out["swing_achieved_mean_mm"] = float(np.mean(achieved)) if achieved else float("nan")
    out["swing_achieved_min_mm"] = float(np.min(achieved)) if achieved else float("nan")
    out["swing_in_contact_pct"] = float(100.0 * np.concatenate(dragging).mean()) if dragging else float("nan")
    tau = np.abs(r["torque"][walk]) if walk.any() else np.zeros((1, N_JOINTS))
    jmax = int(np.argmax(tau.max(axis=0)))
    out["peak_torque_nm"] = float(tau.max())
    dfl = np.degrees(np.abs(r["deflection"][walk])) if walk.any() else np.zeros((1, N_JOINTS))
    out["max_deflection_deg"] = float(dfl.max())
    out["mean_deflection_deg"] = float(dfl.mean())
    out["peak_torque_joint"] = ("right", "left")[jmax // 5] + f" q{jmax % 5 + 1}"
    out["torque_limit_nm"] = 1.8
    out["walk_s"] = traj.duration_s
    if pb.sag_slopes is not None and len(pb.sag_slopes):
        out["sag_fb_slope_right"], out["sag_fb_slope_left"] = (float(v) for v in pb.sag_slopes[-1])
        out["sag_fb_samples"] = int(pb.sag_counts[0])
    return out


COLUMNS = [("case", "case", "{}"), ("fell_text", "fell", "{}"),
           ("forward_mm", "forward mm", "{:.0f}"), ("planned_forward_mm", "planned mm", "{:.0f}"),
           ("lateral_drift_mm", "drift mm", "{:.0f}"), ("heading_change_deg", "heading deg", "{:.1f}"),
           ("max_roll_deg", "roll deg", "{:.1f}"), ("max_pitch_deg", "pitch deg", "{:.1f}"),
           ("max_slip_mm", "slip mm", "{:.1f}"),
           ("cop_err_mean_mm", "CoP-ZMP mean mm", "{:.1f}"), ("cop_err_max_mm", "CoP-ZMP max mm", "{:.1f}"),
           ("cop_at_edge_pct", "CoP at edge %", "{:.0f}"),
           ("swing_lift_mm", "swing lift mm", "{:.1f}"), ("swing_achieved_mean_mm", "clearance mm", "{:.1f}"),
           ("swing_commanded_mm", "commanded mm", "{:.1f}"), ("swing_planned_mm", "planned mm", "{:.1f}"),
           ("swing_in_contact_pct", "swing dragging %", "{:.0f}"),
           ("peak_torque_nm", "peak torque N m", "{:.2f}"), ("max_deflection_deg", "max deflection deg", "{:.1f}")]


def fmt(v, f: str) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float) and not np.isfinite(v):
        return "-"
    return f.format(v)


def format_metrics(m: dict) -> list[str]:
    fell = (f"FELL at {m['fell_at_s']:.2f} s (after {m['fell_after_steps']} steps)" if m["fell"]
            else "did not fall")
    return [
        f"{m['trajectory']} [{m['case']}]: {fell}",
        f"forward travel {m['forward_mm']:.1f} mm of {m['planned_forward_mm']:.1f} mm planned; "
        f"lateral drift {m['lateral_drift_mm']:.1f} mm; heading change {m['heading_change_deg']:.1f} deg "
        f"(max {m['max_abs_heading_deg']:.1f})",
        f"torso max roll {m['max_roll_deg']:.1f} deg, max pitch {m['max_pitch_deg']:.1f} deg; "
        f"foot slip max {m['max_slip_mm']:.1f} mm",
        f"CoP vs ZMP reference: mean {fmt(m['cop_err_mean_mm'], '{:.1f}')} mm, max {fmt(m['cop_err_max_mm'], '{:.1f}')} mm; "
        f"CoP at a sole edge {fmt(m['cop_at_edge_pct'], '{:.0f}')} % of the time",
        f"swing foot: sole point lifted {fmt(m['swing_lift_mm'], '{:.1f}')} mm of {fmt(m['swing_planned_mm'], '{:.1f}')} mm "
        f"planned and {fmt(m['swing_commanded_mm'], '{:.1f}')} mm commanded (mean peak per step); clearance of its lowest corner {fmt(m['swing_achieved_mean_mm'], '{:.1f}')} mm "
        f"(min {fmt(m['swing_achieved_min_mm'], '{:.1f}')}); on the floor {fmt(m['swing_in_contact_pct'], '{:.0f}')} % "
        f"of single support",
        f"peak joint torque {m['peak_torque_nm']:.2f} N m ({m['peak_torque_joint']}) of {m['torque_limit_nm']:.1f} N m stall; "
        f"servo deflection from the goal mean {m['mean_deflection_deg']:.2f} deg, max {m['max_deflection_deg']:.1f} deg",
    ]


def _fell_text(m: dict) -> str:
    return f"at {m['fell_at_s']:.2f} s (step {m['fell_after_steps']})" if m["fell"] else "no"


def markdown_table(rows: list[dict]) -> str:
    rows = [dict(r, fell_text=_fell_text(r)) for r in rows]
    head = "| " + " | ".join(h for _, h, _ in COLUMNS) + " |"
    sep = "|" + "|".join("---" for _ in COLUMNS) + "|"
    body = ["| " + " | ".join(fmt(r.get(k), f) for k, _, f in COLUMNS) + " |" for r in rows]
    return "\n".join([head, sep] + body) + "\n"


def csv_text(rows: list[dict]) -> str:
    import io
    buf = io.StringIO()
    wr = csv.writer(buf, lineterminator="\n")
    keys = list(rows[0].keys())
    wr.writerow(keys)
    for r in rows:
        wr.writerow(["" if r[k] is None else (f"{r[k]:.4f}" if isinstance(r[k], float) else r[k]) for k in keys])
    return buf.getvalue()


# ---------------------------------------------------------------- plots and video
def plots(pb: Playback, out: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon
    r, ref = pb.rec, pb.traj.ref
    out.mkdir(parents=True, exist_ok=True)
    files = []
    t = r["t"]
    walk = t >= 0
    # CoP on the floor with the support polygons (the loaded soles, every 10th tick)
    fig, ax = plt.subplots(figsize=(11, 5))
    for k in range(0, len(t), 10):
        for s in (0, 1):
            if r["sole_n"][k, s] > LOADED_N:
                ax.add_patch(Polygon(r["sole_poly"][k, s], closed=True, fill=False, lw=0.4,
                                     edgecolor=("tab:red", "tab:green")[s], alpha=0.5))
    ax.plot(ref.zmp[:, 0], ref.zmp[:, 1], "k-", lw=1.5, label="ZMP reference")
    ax.plot(r["cop"][walk, 0], r["cop"][walk, 1], "-", color="tab:blue", lw=0.8, label="measured CoP")
    ax.plot(r["com"][walk, 0], r["com"][walk, 1], "--", color="tab:orange", lw=0.8, label="CoM")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm, forward)")
    ax.set_ylabel("y (mm, left)")
    ax.set_title(f"{pb.traj.label} [{pb.variant.name}]: CoP; loaded soles (red right, green left) every 100 ms")
    ax.legend(fontsize=8, loc="upper left")
    files.append(out / "cop_floor.png")
    fig.savefig(files[-1], dpi=110, bbox_inches="tight")
    plt.close(fig)
    # torso angles
    fig, ax = plt.subplots(figsize=(10, 4))
    rpy = np.degrees(r["rpy"])
    for c, name in enumerate(("roll", "pitch", "yaw")):
        ax.plot(t, rpy[:, c], lw=1, label=name)
    ax.set_xlabel("walk time (s)")
    ax.set_ylabel("deg")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("torso angles")
    files.append(out / "torso_angles.png")
    fig.savefig(files[-1], dpi=110, bbox_inches="tight")
    plt.close(fig)
    # swing foot height, planned vs achieved
    fig, axs = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    tr = ref.t - ref.t[0]
    for s, a in zip((0, 1), axs):
        a.plot(tr, ref.foot[:, s, 2], "k--", lw=1, label="planned sole point height")
        a.plot(t, r["sole"][:, s, 2], color=("tab:red", "tab:green")[s], lw=0.8, ls=":", label="achieved: sole point")
        a.plot(t, r["sole_low"][:, s], color=("tab:red", "tab:green")[s], lw=1, label="achieved: lowest sole corner")
        a.set_ylabel(f"{('right', 'left')[s]} (mm)")
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="upper right")
    axs[1].set_xlabel("walk time (s)")
    files.append(out / "swing_height.png")
    fig.savefig(files[-1], dpi=110, bbox_inches="tight")
    plt.close(fig)
    return files


def write_gif(frames: list, path: Path, fps: float) -> Path:
    import imageio.v3 as iio
    path.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(path, np.stack(frames), extension=".gif", duration=1000.0 / fps, loop=0)
    return path
