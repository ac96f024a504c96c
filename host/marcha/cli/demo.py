"""`marcha demo`: the main job on the SITL firmware (what `make demo` runs).

Starts a SITL firmware, uploads the default parameters (host/examples/default.toml is the same
file), walks a few steps, saves the log and the plots under one folder and prints a summary: the
played trajectory's ZMP error and its share of servo ticks inside the support polygon, multi-body
from the logged joint angles and the point mass's beside it (marcha.device.log_zmp.played_zmp), then the firmware's planned-acceleration ZMP error before
and after optimization (the optimizer's criterion) and its share inside, and the worst replanning
window's work against the step's time.
"""
from __future__ import annotations

from pathlib import Path

import click

from marcha.device import logs, log_report
from marcha.cli.common import EXIT_CODES_DOC, CliError
from marcha.cli.device import upload_file
from marcha.cli.session import DEFAULT_TIMEOUT_S, PHYSICS_META, session
from marcha.cli.walk import walk_session
from marcha.gait.paramfile import defaults_param_file, load_param_file, to_toml
from marcha.cli.plot import budget_of, planned_angles_for_log, polygons_for_log


@click.command("demo", epilog=EXIT_CODES_DOC)
@click.option("--out", "out_dir", default="out/demo", show_default=True, type=click.Path(file_okay=False),
              help="folder for the parameters, the log and the PNGs")
@click.option("--steps", default=4, show_default=True, type=int, help="steps to walk")
@click.option("--params", "params_file", type=click.Path(dir_okay=False),
              help="parameter file (default: the firmware's defaults)")
@click.option("--port", "-p", default="sitl", show_default=True, help="`sitl`, or a real robot's port")
@click.option("--timeout", "timeout_s", default=DEFAULT_TIMEOUT_S, show_default=True, type=float)
@click.option("--physics", is_flag=True, help="the SITL's servos are the physics world's (lockstep; docs/physics.md)")
def demo(out_dir: str, steps: int, params_file: str | None, port: str, timeout_s: float, physics: bool) -> None:
    """Start the SITL, upload the default parameters, walk, save log + plots, print a summary."""
    if physics:
        click.get_current_context().meta[PHYSICS_META] = True
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    pf = load_param_file(params_file).check_firmware() if params_file else defaults_param_file()
    (out / "params.toml").write_text(to_toml(pf, f"parameters of this demo ({pf.source})"), encoding="utf-8")
    log_path = out / "walk_log.csv"
    with session(port, timeout_s) as s:
        where = f"SITL on {s.sitl.path}" if s.sitl else port
        if s.sitl is not None and s.sitl.physics:
            where += f" with physics ({s.sitl.physics}, deterministic clock)"
        click.echo(f"demo: {where}, firmware handshake ok (protocol {s.hello['protocol_version']})")
        for line in upload_file(s, pf):
            click.echo(f"demo: {line}")
        r = walk_session(s, log_path, steps, None, progress=True)
        if s.sitl is not None and s.sitl.physics:
            w = s.sitl.world()
            if w and "torso_m" in w:
                (x, y, z), (roll, pitch, yaw) = w["torso_m"], w["rpy_deg"]
                click.echo(f"demo: physics world at {w['t_s']:.2f} s: torso at x {x * 1000:.1f} mm, y {y * 1000:.1f} mm, "
                           f"height {z * 1000:.1f} mm; roll {roll:.1f} deg, pitch {pitch:.1f} deg, yaw {yaw:.1f} deg")
    click.echo(f"demo: log {log_path} ({r['records']} of {r['expected']} records): {r['end']}")
    if r["code"]:
        raise CliError(f"demo walk failed: {r['end']}", r["code"])
    log = logs.read_log(log_path)
    polys = polygons_for_log(log)
    budget = budget_of(log)
    q, q_note = planned_angles_for_log(log)
    for f in log_report.plot_log(log, out / "plots", polys, budget, q_rad=q):
        click.echo(f"demo: wrote {f}")
    click.echo("summary:")
    for line in log_report.format_summary(log_report.summary(log, polys, budget, q_rad=q, q_note=q_note)):
        click.echo(f"  {line}")
