"""`marcha plot LOG --out DIR`: the PNGs of a walk log (see marcha.device.logs)."""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from marcha.device import logs, log_report
from marcha.device import log_zmp
from marcha.device.log_zmp import polygons_for_log
from marcha.device.logs import gait_from_log
from marcha.cli.common import CliError


def app_from_log(log: logs.WalkLog) -> dict | None:
    """The [app] values the walk used (name: C value), from the log's `app_c_values` metadata."""
    from marcha.device.protocol import PROTOCOL
    text = log.meta.get("app_c_values")
    names = [a["name"] for a in PROTOCOL.app_params]
    try:
        vals = [int(v) for v in (text or "").split()]
    except ValueError:
        return None
    return dict(zip(names, vals)) if text and len(vals) == len(names) else None


SAG_ITERATIONS = 8     # at most this many fixed-point iterations of the feed-forward's removal
SAG_CONVERGED_RAD = 1e-5   # done when no angle moves more than this in an iteration (0.1 bam16; each
                           # iteration shrinks the change about 5 times on the default walk)


def planned_angles_for_log(log: logs.WalkLog) -> tuple[np.ndarray | None, str | None]:
    """The planned joint angles (n, 10) rad of a log's records and how they were had, for the
    multi-body played ZMP of the plan: (None, None) when the logged angles are the plan (the log
    says [app] sag_ff = 0, or has no angles / no [app] values: the logged angles stand).

    With sag_ff > 0 the firmware's instants hold the sag feed-forward's offsets (lib/app's sag slice
    adds them in place; the planned angles are not kept), so LOG.q_bam16 are the goals g = q + dq(q).
    The host takes them off with the feed-forward's model (marcha.optimize.sag, the twin of
    lib/sag_ff): q = g - gain dq(q, hip(q), support) by fixed-point iteration from q = g, the hip
    recovered from the logged CoM (the planned pose's) at each iteration (marcha.device.log_zmp.hips_mm),
    the support of the record's reference sample. Records played late (the reference pose) carry
    no offsets and stand as logged."""
    from marcha.optimize import sag
    app = app_from_log(log)
    g = log.angles_rad()
    if app is None or g is None or int(app.get("sag_ff", 0)) == 0 or not len(log):
        return None, None
    gp = gait_from_log(log)
    if gp is None:
        return None, None
    from marcha.gait import reference as gait
    ref = gait.reference(gp)
    every = int(log.meta.get("log_every", "1") or 1)
    sample = np.minimum(log.columns["index"].astype(np.int64) * every, len(ref) - 1)
    support = np.asarray(ref.support)[sample]
    c = sag.compliance_of(app)
    gain = int(app["sag_ff"]) / 100.0
    off = (log.columns["flags"] & logs.FLAG_PLAN_LATE) == 0
    q = g.copy()
    for _ in range(SAG_ITERATIONS):
        hip = log_zmp.hips_mm(log, q)
        dq = gain * sag.compensation(q, hip, support, c)
        q, last = np.where(off[:, None], g - dq, g), q
        if np.abs(q - last).max() <= SAG_CONVERGED_RAD:
            break
    return q, (f"[app] sag_ff {app['sag_ff']} %: the feed-forward's offsets taken off the logged goals "
               f"(marcha.optimize.sag)")


def budget_of(log: logs.WalkLog) -> float | None:
    """The planner's budget per instant in LOG.cycles units: the log's `budget_cycles`, else one
    instant period (gait T / samples_per_step) x the device's `cycles_hz` when the log has both."""
    v = log.meta.get("budget_cycles")
    try:
        if v:
            return float(v)
        hz = float(log.meta.get("cycles_hz", "") or 0)
    except ValueError:
        return None
    gp = gait_from_log(log)
    if gp is None or hz <= 0:
        return None
    from marcha.gait import params as P
    vals = [int(x) for x in log.meta["gait_c_values"].split()]
    names = [s.name for s in P.SPECS["gait"]]
    t_us, n = vals[names.index("T")], vals[names.index("samples_per_step")]
    return (t_us // max(n, 1)) * hz / 1e6 if t_us > 0 else None


@click.command("plot")
@click.argument("log_file", metavar="LOG", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", default="plots", show_default=True, type=click.Path(file_okay=False),
              help="folder for the PNGs")
def plot(log_file: str, out_dir: str) -> None:
    """PNGs from a walk log: ZMP on the floor with the support polygons, ZMP error over time,
    fitness and generations per instant, cycles per instant against the budget."""
    try:
        log = logs.read_log(log_file)
        polys = polygons_for_log(log)
        budget = budget_of(log)
        q, q_note = planned_angles_for_log(log)
        files = log_report.plot_log(log, Path(out_dir), polys, budget, q_rad=q)
    except logs.LogError as e:
        raise CliError(str(e)) from None
    for f in files:
        click.echo(f"wrote {f}")
    for line in log_report.format_summary(log_report.summary(log, polys, budget, q_rad=q, q_note=q_note)):
        click.echo(line)
    if log.end:
        click.echo(f"log ends: {log.end}")
    for note in log.notes:
        click.echo(f"note: {note}")
