"""A walk log's figures and plots (`marcha walk`, `marcha plot`, the demo): the summary of the
played and planned ZMP, the plan's timing and the link's records (summary, format_summary), and
the PNGs of the walk (plot_log). Reads marcha.device.logs and marcha.device.log_zmp."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from marcha.device.log_zmp import (MEASURED_FROM, PLANNED_LABEL, PlayedZmp, attitude_deg, has_estimate, inside_convex,
                                   measured_zmp, planned_soles_mm, played_zmp, polygon_margin)
from marcha.device.logs import (EST_ATTITUDE, EST_COM, EST_LEFT, EST_SOLES, EST_ZMP, FLAG_DEGRADED, FLAG_OPTIMIZED,
                                FLAG_PLAN_LATE, LogError, WalkLog)


def _played_figures(pz: PlayedZmp | None, prefix: str) -> dict:
    """The summary figures of one played ZMP (keys prefix + mean_mm, max_mm, ticks, ...); {} when
    no tick has a second difference."""
    if pz is None or not pz.valid.any():
        return {}
    ok = pz.valid
    e = pz.error[ok]
    out = {f"{prefix}ticks": int(ok.sum()), f"{prefix}ticks_all": len(ok), f"{prefix}gaps": pz.runs - 1,
           f"{prefix}tick_ms": pz.tick_us / 1000.0, f"{prefix}mean_mm": float(e.mean()),
           f"{prefix}max_mm": float(e.max())}
    if pz.margin is not None and np.isfinite(pz.margin[ok]).any():
        m = pz.margin[ok][np.isfinite(pz.margin[ok])]
        out[f"{prefix}inside"] = float((m > 0).mean())
        out[f"{prefix}margin_min_mm"] = float(m.min())
    return out


def _estimate_figures(log: WalkLog, polygons, q_rad) -> dict:
    """The measured state's figures; {} for a log without the estimate, or from a device without
    sensors (no record with a valid attitude, soles or ZMP)."""
    if not has_estimate(log):
        return {}
    f = log.columns["est_flags"]
    if not np.any(f & (EST_ATTITUDE | EST_SOLES | EST_ZMP)):
        return {}
    out = {"est_records": len(log), "est_attitude_share": float(np.mean((f & EST_ATTITUDE) != 0)),
           "est_zmp_share": float(np.mean((f & EST_ZMP) != 0))}
    att = attitude_deg(log)
    if np.isfinite(att[:, 0]).any():
        out["est_roll_max_deg"] = float(np.nanmax(np.abs(att[:, 0])))
        out["est_pitch_max_deg"] = float(np.nanmax(np.abs(att[:, 1])))
    z = measured_zmp(log, q_rad)
    if z is not None and np.isfinite(z[:, 0]).any():
        ok = np.isfinite(z[:, 0])
        zr = np.stack([log.mm("zmp_ref_x_um"), log.mm("zmp_ref_y_um")], axis=1)
        e = np.linalg.norm(z[ok] - zr[ok], axis=1)
        out.update(meas_mean_mm=float(e.mean()), meas_max_mm=float(e.max()), meas_records=int(ok.sum()))
        if polygons is not None:
            rows = np.flatnonzero(ok)
            m = [polygon_margin(polygons[r], z[r]) for r in rows if polygons[r] is not None and len(polygons[r]) >= 3]
            if m:
                out["meas_inside"] = float(np.mean(np.array(m) > 0))
                out["meas_margin_min_mm"] = float(np.min(m))
    return out


def summary(log: WalkLog, polygons: list[np.ndarray] | None = None, budget_cycles: float | None = None,
            q_rad: np.ndarray | None = None, q_note: str | None = None) -> dict:
    """The figures `marcha walk` and `make demo` print. The played ZMP (keys played_*) is the
    multi-body one when the log has the joint angles (played_body), else the point mass's; the
    point mass's figures also stand as pm_* beside a multi-body headline. q_rad / q_note: the
    planned angles when they are not the logged ones (the sag feed-forward taken off) and how
    they were had (printed)."""
    s: dict = {"records": len(log)}
    rec = log.records()
    s["records_produced"], s["records_lost"] = rec["produced"], rec["lost"]
    s["records_dropped"] = rec["dropped"]
    if not len(log):
        return s
    for which in ("before", "after"):
        e = log.zmp_error_mm(which)
        s[f"err_{which}_mean_mm"] = float(e.mean())
        s[f"err_{which}_max_mm"] = float(e.max())
    flags = log.columns["flags"]
    s["optimized"] = int(np.sum(flags & FLAG_OPTIMIZED != 0))
    s["plans_late"] = int(np.sum(flags & FLAG_PLAN_LATE != 0))
    s["degraded"] = int(np.sum(flags & FLAG_DEGRADED != 0))
    s["windows"] = int(log.columns["step"].max()) + 1        # planning windows (start + k steps + stop)
    s["steps"] = int(log.meta["steps"]) if log.meta.get("steps", "").isdigit() else s["windows"] - 1
    cyc = log.columns["cycles"]
    s["cycles_max"] = int(cyc.max())
    s["cycles_unit"] = log.meta.get("cycles_unit", "cycles")
    s["cycles_mean"] = float(cyc.mean())
    if budget_cycles:
        s["budget_cycles"] = float(budget_cycles)
        s["cycles_max_share"] = float(cyc.max() / budget_cycles)
    # a step's plan is one window's work, made while the step before plays (in slices of at most 2 ms
    # between the 10 ms servo ticks): its budget is the step's time, budget_cycles x instants a step.
    # Windows of the walk (step >= 1: step 0 is planned before START) with every instant logged.
    steps, insts = log.columns["step"], log.columns["instant"]
    n_meta = log.meta.get("samples_per_step", "")
    n = int(n_meta) if n_meta.isdigit() else int(insts.max()) + 1
    wins = {int(k): int(cyc[steps == k].sum()) for k in np.unique(steps)
            if k >= 1 and len(np.unique(insts[steps == k])) == n}
    if wins:
        k = max(wins, key=wins.get)
        s["window_cycles_max"], s["window_cycles_step"] = wins[k], k
        if budget_cycles:
            s["step_budget_cycles"] = float(budget_cycles) * n
            s["window_share"] = wins[k] / s["step_budget_cycles"]
    if polygons is not None:
        for which in ("before", "after"):
            pts = np.stack([log.mm(f"zmp_{which}_x_um"), log.mm(f"zmp_{which}_y_um")], axis=1)
            s[f"inside_{which}"] = float(inside_convex(pts, polygons).mean())
    if not all(f"com_{a}_um" in log.columns for a in "xyz"):
        s["played_none"] = "the log has no CoM columns"
        return s
    s.update(_estimate_figures(log, polygons, q_rad))
    pm = _played_figures(played_zmp(log, polygons, body="point mass"), "pm_")
    mb = _played_figures(played_zmp(log, polygons, body="multi-body", q_rad=q_rad), "played_")
    if mb:
        s.update(mb, played_body="multi-body", **pm)
        if q_note:
            s["played_q_note"] = q_note
    elif pm:
        s.update({"played_" + k[3:]: v for k, v in pm.items()}, played_body="point mass")
        if log.angles_rad() is None:
            s["played_body_why"] = "the log has no joint angles"
    else:
        s["played_none"] = "too few consecutive records"
    return s


def format_summary(s: dict) -> list[str]:
    lost_line = []
    if s.get("records_lost"):
        d = s.get("records_dropped")
        lost_line = [f"LOG records LOST: {s['records_lost']} of {s['records_produced']} produced"
                     + (f" ({d} dropped by the device: its host link was full)" if d else "")]
    if s.get("records", 0) == 0:
        return ["no log record received"] + lost_line
    lines = lost_line + [f"records {s['records']} over {s['steps']} step{'s' if s['steps'] != 1 else ''} "
             f"({s['windows']} planning windows); {s['optimized']} instants optimized, "
             f"{s['plans_late']} played late (reference pose)"
             + (f", {s['degraded']} degraded (the window's evaluation budget capped their GA)" if s.get("degraded") else "")]
    if "played_mean_mm" in s:
        skipped = s["played_ticks_all"] - s["played_ticks"]
        body = s["played_body"] + (f": {s['played_body_why']}" if s.get("played_body_why") else "")
        lines.append(f"played ZMP (the trajectory sent to the servos, {body}): error mean {s['played_mean_mm']:.2f} mm, "
                     f"max {s['played_max_mm']:.2f} mm over {s['played_ticks']} servo ticks"
                     + (f" ({skipped} next to {s['played_gaps']} record gap(s) left out)" if skipped else ""))
        if "played_inside" in s:
            lines.append(f"played ZMP inside the support polygon: {100 * s['played_inside']:.1f} % of the ticks, "
                         f"smallest margin {s['played_margin_min_mm']:.2f} mm")
        if s["played_body"] == "multi-body":
            lines.append(f"  (from the logged joint angles at the {s['played_tick_ms']:g} ms servo ticks, interpolated "
                         f"as the firmware plays its goals, at the hip the logged CoM gives; the link centres' second "
                         f"differences, none across a record gap"
                         + (f"; {s['played_q_note']}" if s.get("played_q_note") else "") + ")")
            if "pm_mean_mm" in s:
                lines.append(f"played ZMP, point mass at the logged CoM: error mean {s['pm_mean_mm']:.2f} mm, "
                             f"max {s['pm_max_mm']:.2f} mm"
                             + (f"; inside {100 * s['pm_inside']:.1f} %, smallest margin {s['pm_margin_min_mm']:.2f} mm"
                                if "pm_inside" in s else ""))
        else:
            lines.append(f"  (from the logged CoMs at the {s['played_tick_ms']:g} ms servo ticks, interpolated as the "
                         f"firmware plays its goals; second differences, none across a record gap; point mass at the CoM)")
    else:
        lines.append(f"played ZMP: not computed ({s.get('played_none', 'too few consecutive records')})")
    lines += [f"{PLANNED_LABEL}, ZMP error before optimization: mean {s['err_before_mean_mm']:.2f} mm, "
              f"max {s['err_before_max_mm']:.2f} mm",
              f"{PLANNED_LABEL}, ZMP error after optimization:  mean {s['err_after_mean_mm']:.2f} mm, "
              f"max {s['err_after_max_mm']:.2f} mm"]
    if "inside_after" in s:
        lines.append(f"{PLANNED_LABEL}, ZMP inside the support polygon: {100 * s['inside_before']:.1f} % before, "
                     f"{100 * s['inside_after']:.1f} % after")
    if "meas_mean_mm" in s:
        lines.append(f"measured ZMP (the soles) vs reference: error mean {s['meas_mean_mm']:.2f} mm, max "
                     f"{s['meas_max_mm']:.2f} mm over {s['meas_records']} records "
                     f"({100 * s['est_zmp_share']:.1f} % of them valid)"
                     + (f"; inside the support polygon {100 * s['meas_inside']:.1f} %, smallest margin "
                        f"{s['meas_margin_min_mm']:.2f} mm" if "meas_inside" in s else ""))
        lines.append(f"  ({MEASURED_FROM})")
    elif "est_records" in s:
        lines.append(f"measured ZMP: none valid ({100 * s['est_zmp_share']:.1f} % of the records: soles absent or faulted)")
    if "est_roll_max_deg" in s:
        lines.append(f"torso attitude (the IMU's estimate): |roll| max {s['est_roll_max_deg']:.2f} deg, |pitch| max "
                     f"{s['est_pitch_max_deg']:.2f} deg ({100 * s['est_attitude_share']:.1f} % of the records valid)")
    unit = s.get("cycles_unit", "cycles")
    slices = "in slices of at most 2 ms between the 10 ms servo ticks"
    if "window_share" in s:
        lines.append(f"replanning work: worst window {s['window_cycles_max']} of the {s['step_budget_cycles']:.0f} "
                     f"{unit} a step has ({100 * s['window_share']:.2f} %; each step planned while the one before plays, "
                     f"{slices}); worst instant {s['cycles_max']}")
    elif "window_cycles_max" in s:
        lines.append(f"replanning work: worst window {s['window_cycles_max']} {unit}, worst instant {s['cycles_max']} "
                     f"({slices}; no budget in the log)")
    else:
        lines.append(f"replanning work: worst instant {s['cycles_max']} {unit} ({slices}; no whole window in the log)")
    return lines


# ---------------------------------------------------------------- plots
def plot_log(log: WalkLog, out_dir: str | Path, polygons: list[np.ndarray] | None = None,
             budget_cycles: float | None = None, q_rad: np.ndarray | None = None) -> list[Path]:
    """Write the four PNGs of a log into out_dir; returns their paths. The played ZMP leads: the
    multi-body one (q_rad: the planned angles when not the logged ones) and the point mass's beside it."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon as MplPolygon

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if not len(log):
        raise LogError(f"{log.path}: no record to plot")
    t = log.t_s
    pz = played_zmp(log, q_rad=q_rad)                 # multi-body (None without logged angles)
    pm = played_zmp(log, body="point mass")
    written = []
    title = Path(log.path).name + ("" if not log.end else f" ({log.end})")

    # 1. floor projection
    fig, ax = plt.subplots(figsize=(9, 5))
    if polygons is not None:
        seen = set()
        for poly in polygons:
            if poly is None:
                continue
            key = tuple(np.round(poly, 1).ravel())
            if key in seen:
                continue
            seen.add(key)
            ax.add_patch(MplPolygon(poly[np.argsort(np.arctan2(*(poly - poly.mean(0)).T[::-1]))],
                                    closed=True, fill=True, alpha=0.06, ec="0.5", lw=0.5))
    ax.plot(log.mm("zmp_ref_x_um"), log.mm("zmp_ref_y_um"), "k-", lw=1.5, label="ZMP reference")
    if pz is not None:
        ax.plot(pz.zmp[:, 0], pz.zmp[:, 1], "-", lw=1.0, color="tab:orange",
                label="played ZMP, multi-body (the servo goals at the ticks)")
    if pm is not None:
        ax.plot(pm.zmp[:, 0], pm.zmp[:, 1], "-", lw=0.6, color="tab:brown", alpha=0.7,
                label="played ZMP, point mass at the logged CoM")
    ax.plot(log.mm("zmp_before_x_um"), log.mm("zmp_before_y_um"), ".", ms=3, color="tab:red",
            label=f"ZMP before optimization, {PLANNED_LABEL}")
    ax.plot(log.mm("zmp_after_x_um"), log.mm("zmp_after_y_um"), ".", ms=3, color="tab:blue",
            label=f"ZMP after optimization, {PLANNED_LABEL}")
    if "com_x_um" in log.columns:
        ax.plot(log.mm("com_x_um"), log.mm("com_y_um"), "-", lw=0.8, color="tab:green", label="CoM")
    zm = measured_zmp(log, q_rad)
    if zm is not None and np.isfinite(zm[:, 0]).any():
        ax.plot(zm[:, 0], zm[:, 1], "-", lw=1.0, color="tab:cyan", label="measured ZMP (the soles)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (mm, forward)")
    ax.set_ylabel("y (mm, left)")
    ax.set_title(f"ZMP on the floor{', support polygons shaded' if polygons is not None else ''}: {title}")
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    written.append(_save(fig, out / "zmp_floor.png"))

    # 2. ZMP error over time
    fig, ax = plt.subplots(figsize=(9, 4))
    if pz is not None:
        ax.plot(pz.t_s, pz.error, color="tab:orange", lw=1.2,
                label="played, multi-body (the servo goals at the ticks; link centres' second differences)")
    if pm is not None:
        ax.plot(pm.t_s, pm.error, color="tab:brown", lw=0.8, alpha=0.7,
                label="played, point mass (the logged CoM's second differences)")
    ax.plot(t, log.zmp_error_mm("before"), color="tab:red", lw=1, label=f"before optimization, {PLANNED_LABEL}")
    ax.plot(t, log.zmp_error_mm("after"), color="tab:blue", lw=1, label=f"after optimization, {PLANNED_LABEL}")
    if zm is not None and np.isfinite(zm[:, 0]).any():
        zr = np.stack([log.mm("zmp_ref_x_um"), log.mm("zmp_ref_y_um")], axis=1)
        ax.plot(t, np.linalg.norm(zm - zr, axis=1), color="tab:cyan", lw=1, label="measured (the soles)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("|ZMP - ZMP reference| (mm)")
    ax.set_title(f"ZMP error (played: per servo tick; planned acceleration: per instant): {title}", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    written.append(_save(fig, out / "zmp_error.png"))

    # 3. fitness and generations
    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(t, log.columns["fitness"] / 1000.0, color="tab:purple", lw=1, label="best fitness")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("best fitness (mm)")
    ax2 = ax.twinx()
    ax2.step(t, log.columns["generations"], where="mid", color="tab:orange", lw=0.8, label="generations")
    ax2.set_ylabel("generations used")
    ax.set_title(f"Fitness and generations per instant: {title}")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=8)
    ax.grid(alpha=0.3)
    written.append(_save(fig, out / "fitness_generations.png"))

    # 4. cycles against the budget
    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(t, log.columns["cycles"], color="tab:gray", lw=1, label="planner work used")
    if budget_cycles:
        ax.axhline(budget_cycles, color="tab:red", ls="--", label=f"budget ({budget_cycles:.0f})")
    late = (log.columns["flags"] & FLAG_PLAN_LATE) != 0
    if late.any():
        ax.plot(t[late], log.columns["cycles"][late], "rx", label="plan late")
    cmax = float(log.columns["cycles"].max())
    if budget_cycles and cmax > 0 and budget_cycles / cmax > 20:
        ax.set_yscale("log")                 # the budget dwarfs the work: keep both readable
    ax.set_xlabel("time (s)")
    ax.set_ylabel(log.meta.get("cycles_unit", "cycles") + " per instant")
    ax.set_title(f"Replanning work per instant: {title}")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    written.append(_save(fig, out / "cycles.png"))

    # 5. the state estimate (protocol 6): measured against reference ZMP, attitude, the feet's forces
    if has_estimate(log) and zm is not None and (np.isfinite(zm[:, 0]).any() or np.isfinite(attitude_deg(log)[:, 0]).any()):
        zr = np.stack([log.mm("zmp_ref_x_um"), log.mm("zmp_ref_y_um")], axis=1)
        fig, axs = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
        for k, name in enumerate(("x", "y")):
            axs[k].plot(t, zr[:, k], "k-", lw=1.2, label="ZMP reference")
            axs[k].plot(t, zm[:, k], "-", color="tab:cyan", lw=1.0, label="measured ZMP (the soles)")
            if "cp_x_um" in log.columns and planned_soles_mm(log, q_rad) is not None:
                sup = ((log.columns["est_flags"] & EST_LEFT) != 0).astype(int)
                base = planned_soles_mm(log, q_rad)[np.arange(len(log)), sup, k]
                cp = base + log.mm(f"cp_{name}_um")
                cp[(log.columns["est_flags"] & EST_COM) == 0] = np.nan
                axs[k].plot(t, cp, "-", color="tab:purple", lw=0.8, alpha=0.8, label="capture point (estimate)")
            axs[k].set_ylabel(f"{name} (mm)")
            axs[k].legend(fontsize=8, loc="best")
            axs[k].grid(alpha=0.3)
        att = attitude_deg(log)
        axs[2].plot(t, att[:, 0], color="tab:red", lw=1, label="roll")
        axs[2].plot(t, att[:, 1], color="tab:blue", lw=1, label="pitch")
        axs[2].set_ylabel("torso (deg)")
        axs[2].legend(fontsize=8)
        axs[2].grid(alpha=0.3)
        if "foot_force_mn_0" in log.columns:
            axs[3].plot(t, log.columns["foot_force_mn_0"] / 1000.0, color="tab:orange", lw=1, label="right foot")
            axs[3].plot(t, log.columns["foot_force_mn_1"] / 1000.0, color="tab:green", lw=1, label="left foot")
        axs[3].set_ylabel("sole force (N)")
        axs[3].set_xlabel("time (s)")
        axs[3].legend(fontsize=8)
        axs[3].grid(alpha=0.3)
        axs[0].set_title(f"The state estimate on the chip: {title}", fontsize=10)
        written.append(_save(fig, out / "estimate.png"))
    return written


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt
    plt.close(fig)
    return path
