"""`marcha plot LOG --out DIR`: the PNGs of a walk log (see marcha.logplot)."""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from . import logplot
from .cli_common import CliError


def gait_from_log(log: logplot.WalkLog):
    """The GaitParams the walk used, from the log's `gait_c_values` metadata (None if absent)."""
    from . import params as P
    text = log.meta.get("gait_c_values")
    if not text:
        return None
    vals = [int(v) for v in text.split()]
    specs = P.SPECS["gait"]
    if len(vals) != len(specs):
        return None
    try:
        return P.make("gait", {s.name: s.from_c(v) for s, v in zip(specs, vals)})
    except P.ParamError:
        return None


def polygons_for_log(log: logplot.WalkLog) -> list[np.ndarray] | None:
    """Support polygon (vertices, mm) of every logged instant, from the gait reference of issue 3
    for the walk's parameters; None when the reference module or the parameters are unavailable."""
    gp = gait_from_log(log)
    if gp is None:
        return None
    try:
        from . import gait
    except ImportError:
        return None
    fn = getattr(gait, "support_polygons", None)
    if fn is None:
        return None
    polys = fn(gp)                                   # one (m, 2) array per sample of the walk
    n = gp.samples_per_step
    out = []
    for step, inst in zip(log.columns["step"], log.columns["instant"]):
        i = int(step) * n + int(inst)
        out.append(np.asarray(polys[i], dtype=float) if 0 <= i < len(polys) else None)
    return out


def budget_of(log: logplot.WalkLog) -> float | None:
    v = log.meta.get("budget_cycles")
    try:
        return float(v) if v else None
    except ValueError:
        return None


@click.command("plot")
@click.argument("log_file", metavar="LOG", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", default="plots", show_default=True, type=click.Path(file_okay=False),
              help="folder for the PNGs")
def plot(log_file: str, out_dir: str) -> None:
    """PNGs from a walk log: ZMP on the floor with the support polygons, ZMP error over time,
    fitness and generations per instant, cycles per instant against the budget."""
    try:
        log = logplot.read_log(log_file)
        polys = polygons_for_log(log)
        budget = budget_of(log)
        files = logplot.plot_log(log, Path(out_dir), polys, budget)
    except logplot.LogError as e:
        raise CliError(str(e)) from None
    for f in files:
        click.echo(f"wrote {f}")
    for line in logplot.format_summary(logplot.summary(log, polys, budget)):
        click.echo(line)
    if log.end:
        click.echo(f"log ends: {log.end}")
    for note in log.notes:
        click.echo(f"note: {note}")
