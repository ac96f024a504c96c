"""One candidate of the gait search: its walk, its figures, its objective.

``evaluate(task)`` is a pure function of a picklable task (the candidate's index and parameter
values, the robustness cases, the constraints): the same task gives the same result on any engine
and in any process (the GA is seeded from the task, the physics world is deterministic). Steps,
cheapest first; a candidate stops at the first constraint it fails:

1. the parameter set is validated (definition ranges, cross-field rules, firmware limits);
2. the optimizer plans the walk (marcha.optimize.walks.walk_joints: per-instant GA);
3. the on-chip planner proxy: every planner window's time on the chip, from the GA twin's
   evaluation count per instant (the C GA makes the same draws and decisions), the poses of the
   played-consistent correction ([ga] correct) and bench-m4's flash-model figures, within
   ``window_share`` of the step T (marcha.optimize.chip_time);
4. the played trajectory's ZMP figures (marcha.optimize.played) against the targets, of the plan
   (the poses the robot is meant to take, not the sag feed-forward's goals);
5. the physics walk of the goals (the plan with the [app] sag feed-forward) on servos with the
   [app] compliance, in each robustness case, the hardest first ("all combined"), stopping at
   the first fall.

Objective (CMA-ES minimizes it): a feasible candidate scores minus its worst-case forward speed
(mm/s, the slowest case); an infeasible one scores above every feasible one, lower the further
it got (``PENALTY`` per constraint stage left, less the share of the failing walk it finished).
"""
from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from marcha.optimize.chip_time import correction_poses, window_times_s

PENALTY = 1000.0


def support_margin(rec: dict, walk_mask: np.ndarray) -> np.ndarray:
    """Signed distance (mm, > 0 inside) of the measured CoP to the polygon of the loaded soles,
    at every walk tick with a loaded sole."""
    from marcha.gait.polygon import convex_hull
    from marcha.optimize.played import polygon_margin
    from marcha.physics.walk_figures import LOADED_N
    cop = rec["cop"]
    out = []
    for k in np.nonzero(walk_mask & np.isfinite(cop[:, 0]))[0]:
        loaded = rec["sole_n"][k] > LOADED_N
        if loaded.any():
            out.append(polygon_margin(convex_hull(rec["sole_poly"][k][loaded].reshape(-1, 2)), cop[k]))
    return np.array(out)


def _params(values: dict):
    """(ParamSet, validated [app] table: missing fields take their defaults) of a candidate's values."""
    from marcha.gait import params as P
    from marcha.gait.paramfile import check_app_table
    ps = P.ParamSet(gait=P.make("gait", values["gait"]), ga=P.make("ga", values["ga"]))
    return ps, check_app_table(values.get("app", {}))


def planned_walk(ps, source: str):
    """(gait reference, joints (n, 10) rad, hips (n, 3) mm, GA evaluations per instant) of the
    optimizer's walk (source "optimized" or "smoothed", as marcha.optimize.walks.walk_joints): the
    plan, on the hip corrected ``[ga] correct`` times and with the ``[ga] fitness`` targets
    (marcha.optimize.consistent.gait_refs); the reference returned is the corrected one."""
    from marcha.optimize import consistent, ga_smooth, gait_run
    ref, refs = consistent.gait_refs(ps)
    run = gait_run.optimize_gait(refs, ps.ga)
    qr, ql = run.joints_rad()
    q, hip = np.concatenate([qr, ql], 1), np.asarray(run.hip, dtype=float)
    if source == "smoothed":
        n = 2 * ps.gait.samples_per_step
        q = ga_smooth.smooth_joints(q, ps.ga.harmonics, n)
        hip = ga_smooth.smooth_joints(hip, ps.ga.harmonics, n)
    return ref, q, hip, np.array([r.evals for r in run.results])


def servo_goals(ref, q, hip, app: dict) -> np.ndarray:
    """The goals (n, 10) rad the firmware sends for planned joints q: the [app] table's sag
    feed-forward (marcha.optimize.sag; sag_ff 0: the plan itself)."""
    if not app.get("sag_ff", 0):
        return q
    from marcha.optimize import sag
    return sag.compensate(ref, q, hip, app)


def evaluate(task: dict) -> dict:
    """A candidate's result (see the module doc). task: index, values (group -> field -> value,
    already decoded), rejected (None or why), repairs, cases (Variants), source, targets."""
    import marcha.physics  # noqa: F401  (MUJOCO_GL before mujoco loads)
    from marcha.optimize.played import played_figures
    from marcha.physics import walk
    from marcha.physics import walk_figures
    t_cpu = time.process_time()
    cases = task["cases"]
    stages = 3 + len(cases)          # params, on-chip, played, then one stage per case
    res = {"index": task["index"], "values": task["values"], "repairs": task.get("repairs", []),
           "feasible": False, "fail": None, "speed_mm_s": None, "margin_mm": None, "cases": []}

    def done(stage_left: float, why: str) -> dict:
        res["fail"] = why
        res["f"] = float(PENALTY * stage_left)
        res["cpu_s"] = time.process_time() - t_cpu
        return res

    if task.get("rejected"):
        return done(stages, task["rejected"])
    ps, app = _params(task["values"])
    ref, q, hip, evals = planned_walk(ps, task["source"])
    n = ps.gait.samples_per_step
    win = window_times_s(np.asarray(evals), n, ps.ga.harmonics, correction_poses(ref, ps.ga.correct, ps.ga.fitness),
                         sag=app["sag_ff"] > 0)
    budget = task["targets"]["window_share"] * ps.gait.T
    res["window_s"] = float(win.max())
    res["window_budget_s"] = float(budget)
    if win.max() > budget:
        return done(stages - 1 + min(1.0, win.max() / budget - 1.0) * 0.99,
                    f"on-chip planner window {win.max():.3f} s > {budget:.3f} s ({task['targets']['window_share']:g} T)")
    # the played figures of the plan: the poses the robot is meant to take (the sag feed-forward's
    # offsets make compliant servos reach them; on the goals they would be counted as pose errors)
    pf = played_figures(ref, q, hip).summary()
    res["played"] = pf
    tg = task["targets"]
    tz, ti = tg.get("played_zmp_mean_mm"), tg.get("played_inside_pct")
    tx, tm = tg.get("played_zmp_max_mm"), tg.get("played_margin_min_mm")
    miss = []
    if tz is not None and pf["zmp_mean_mm"] > tz:
        miss.append(f"played ZMP error mean {pf['zmp_mean_mm']:.1f} mm > {tz:g} mm")
    if tx is not None and pf["zmp_max_mm"] > tx:
        miss.append(f"played ZMP error max {pf['zmp_max_mm']:.1f} mm > {tx:g} mm")
    if ti is not None and pf["inside_pct"] < ti:
        miss.append(f"played ZMP inside {pf['inside_pct']:.1f} % < {ti:g} %")
    if tm is not None and pf["margin_min_mm"] < tm:
        miss.append(f"played ZMP margin min {pf['margin_min_mm']:.1f} mm < {tm:g} mm")
    if miss:
        excess = (max(0.0, pf["zmp_mean_mm"] - tz) / tz if tz else 0.0) + \
                 (max(0.0, pf["zmp_max_mm"] - tx) / tx if tx else 0.0) + \
                 (max(0.0, ti - pf["inside_pct"]) / max(ti, 1e-9) if ti else 0.0) + \
                 (max(0.0, tm - pf["margin_min_mm"]) / max(abs(tm), 1.0) if tm is not None else 0.0)
        return done(stages - 2 + min(1.0, excess) * 0.99, "; ".join(miss))
    # physics plays the goals, on servos with the [app] group's compliance (as the firmware's torque-on)
    traj = walk.trajectory(ref, servo_goals(ref, q, hip, app), hip, f"candidate {task['index']}")
    comp = (app["servo_margin"], app["servo_slope"], app["servo_punch"])
    speeds, margins = [], []
    for i, v in enumerate(cases):
        pb = walk.play(traj, replace(v, compliance=comp))
        m = walk_figures.metrics(pb)
        r = pb.rec
        mask = r["t"] >= 0.0
        mg = support_margin(r, mask)
        row = {"case": v.name, "fell": m["fell"], "fell_at_s": m["fell_at_s"], "fell_after_steps": m["fell_after_steps"],
               "forward_mm": m["forward_mm"], "walk_s": m["walk_s"],
               "speed_mm_s": m["forward_mm"] / m["walk_s"] if m["walk_s"] > 0 else 0.0,
               "margin_mm": float(np.percentile(mg, 5)) if len(mg) else float("nan"),
               "cop_err_mean_mm": m["cop_err_mean_mm"], "max_slip_mm": m["max_slip_mm"],
               "heading_change_deg": m["heading_change_deg"], "lateral_drift_mm": m["lateral_drift_mm"],
               "clearance_mm": m["swing_achieved_mean_mm"]}
        res["cases"].append(row)
        if m["fell"]:
            got = max(0.0, min(1.0, (m["fell_at_s"] or 0.0) / max(m["walk_s"], 1e-9)))
            return done(len(cases) - i - got * 0.99,
                        f"fell in case {v.name!r} at {m['fell_at_s']:.2f} s (step {m['fell_after_steps']} of {ps.gait.k})")
        speeds.append(row["speed_mm_s"])
        margins.append(row["margin_mm"])
    res["feasible"] = True
    res["speed_mm_s"] = float(min(speeds))
    res["margin_mm"] = float(np.nanmin(margins)) if not all(math.isnan(x) for x in margins) else float("nan")
    res["f"] = -res["speed_mm_s"]
    res["cpu_s"] = time.process_time() - t_cpu
    return res

