"""`marcha sensors` (the IMU's and the soles' readings and faults) and `marcha calibrate soles` (each
FSR cell's gain, docs/sensors.md "Calibrating the soles")."""
from __future__ import annotations

import time
from pathlib import Path

import click
import numpy as np

from marcha.cli.common import EXIT_CODES_DOC, EXIT_FAILURE, CliError
from marcha.cli.session import Session, port_options, session
from marcha.device.protocol import PROTOCOL
from marcha.gait import params as P
from marcha.gait.paramfile import GROUP_ORDER, field_names
from marcha.sense import calibrate as cal
from marcha.sense import estimator as est

P_ = PROTOCOL
EST_BITS = ("attitude", "soles", "ZMP", "left support", "kinematic support", "right loaded", "left loaded", "CoM settled")
SOLE_WHERE = [f"cell {c} ({'right' if c < 4 else 'left'} {cal.CELL_NAMES[c % 4]})" for c in range(8)] + \
    ["right foot", "left foot", "ADC"]


def _flags(f: int) -> str:
    return ", ".join(n for i, n in enumerate(EST_BITS) if f >> i & 1) or "none"


def _sole_faults(m: int) -> str:
    return ", ".join(w for i, w in enumerate(SOLE_WHERE) if m >> i & 1) or "none"


def sensor_lines(r: dict) -> list[str]:
    """The text of one SENSORS reply."""
    lines = []
    if r["sensors"] & 1:
        fault = P_.sensor_fault_name(r["imu_fault"]) if r["imu_fault"] else "none"
        raw = r["imu_raw"]
        g = [v / 128.0 / 65.5 for v in r["gyro_bias_q7"]]
        lines.append(f"IMU (MPU-6050): last read {'ok' if r['imu_status'] == 0 else P_.sensor_fault_name(r['imu_status'])}, "
                     f"fault {fault}, gyro bias {'calibrated' if r['imu_calibrated'] else 'not calibrated'} "
                     f"({', '.join(f'{v:+.2f}' for v in g)} deg/s), {r['cal_refusals']} calibration window(s) refused")
        lines.append(f"  raw AX AY AZ {raw[0]} {raw[1]} {raw[2]} ({', '.join(f'{v / 8192:+.3f}' for v in raw[:3])} g), "
                     f"TEMP {raw[3]} ({raw[3] / 340 + 36.53:.1f} C), GX GY GZ {raw[4]} {raw[5]} {raw[6]}")
        lines.append(f"  attitude: roll {r['roll_bam16'] * 360 / 65536:+.2f} deg, pitch {r['pitch_bam16'] * 360 / 65536:+.2f} deg")
    else:
        lines.append("IMU: not wired to the firmware")
    if r["sensors"] & 2:
        lines.append(f"soles (FSR 402): faults {_sole_faults(r['sole_faults'])}")
        for f, name in ((0, "right"), (1, "left")):
            cells = "  ".join(f"{r['counts'][4 * f + k]:>4} ({r['cell_mn'][4 * f + k] / 1000:5.2f} N)" for k in range(4))
            lines.append(f"  {name:<5} counts (force): {cells}   sum {sum(r['cell_mn'][4 * f:4 * f + 4]) / 1000:.2f} N")
    else:
        lines.append("soles: not wired to the firmware")
    lines.append(f"estimate flags: {_flags(r['est_flags'])}")
    return lines


@click.command("sensors", epilog=EXIT_CODES_DOC)
@click.option("--watch", type=float, default=None, metavar="SECONDS", help="repeat every 0.5 s for this long")
@port_options
def sensors_cmd(watch: float | None, port: str | None, timeout_s: float) -> None:
    """The IMU's and the soles' raw readings, calibration, faults and the estimate's flags."""
    with session(port, timeout_s) as s:
        end = time.monotonic() + (watch or 0.0)
        while True:
            r = s.request("GET_SENSORS", "sensors")[1]
            for line in sensor_lines(r):
                click.echo(line)
            if time.monotonic() >= end:
                break
            time.sleep(0.5)
            click.echo("")


# ---------------------------------------------------------------- calibrate
@click.group("calibrate")
def calibrate_group() -> None:
    """Calibrate the robot's sensors (the values go to the [app] group)."""


def _gait_wire(s: Session, steps: int, period_s: float) -> tuple[list[int], list[int]]:
    """(the device's gait group, the calibration walk's): steps in place of `period_s` each, the ZMP
    reference sweeping each sole as far as the gait allows (Zx 40 mm along it, Zy 20 mm across), so
    the weight moves over every cell."""
    g = GROUP_ORDER.index("gait")
    cur = list(s.request("GET_PARAMS", "read the gait group", group=g)[1]["values"])
    spec = {sp.name: sp for sp in P.SPECS["gait"]}
    walk = list(cur)
    for name, v in (("k", steps), ("T", period_s), ("Tss", 0.8 * period_s), ("Tsd", 0.2 * period_s), ("Lp", 0.0),
                    ("Zx", spec["Zx"].max), ("Zy", spec["Zy"].max)):
        walk[spec[name].index] = spec[name].to_c(v)
    return cur, walk


def collect(s: Session, steps: int, period_s: float, progress=None) -> list[dict]:
    """The calibration walk on the device: standing 2 s, then `steps` slow steps in place; every
    SENSORS reply meanwhile (the device's gait group restored after)."""
    g = GROUP_ORDER.index("gait")
    cur, walk = _gait_wire(s, steps, period_s)
    st = s.request("GET_STATUS")[1]
    if st["state"] != P_.state["IDLE"]:
        raise CliError(f"calibrate: the device is {P_.state_name(st['state'])}; it must be IDLE (CLEAR, or wait)", EXIT_FAILURE)
    s.request("SET_PARAMS", "the calibration walk's gait", group=g, count=len(walk), values=walk)
    samples = []
    try:
        s.request("TORQUE", "torque on", on=1)
        s.request("PLAN", "plan the calibration walk")
        t_end = time.monotonic() + 2.0 + (steps + 2) * period_s + 30.0
        started = False
        t_stand = time.monotonic() + 2.0
        while time.monotonic() < t_end:
            r = s.request("GET_SENSORS", "sensors")[1]
            samples.append(r)
            st = s.request("GET_STATUS")[1]
            state = P_.state_name(st["state"])
            if state in ("FAULT", "ESTOP"):
                raise CliError(f"calibrate: the device went to {state} during the walk", EXIT_FAILURE)
            if not started and state == "READY" and time.monotonic() >= t_stand:
                s.request("START", "start the calibration walk")
                started = True
            elif started and state == "IDLE":
                break
            if progress:
                progress(len(samples), state)
            time.sleep(0.02)
        else:
            raise CliError("calibrate: the calibration walk did not end in time", EXIT_FAILURE)
    finally:
        s.request("SET_PARAMS", "restore the gait group", group=g, count=len(cur), values=cur)
    return samples


def fit_samples(samples: list[dict]) -> cal.Fit:
    """The gains from SENSORS replies: counts, and the vertical specific force from the IMU where the
    attitude is valid (else g: the robot nearly at rest)."""
    bad = next((r for r in samples if r["sole_faults"]), None)
    if bad is not None:
        raise CliError(f"calibrate: the soles report a fault ({_sole_faults(bad['sole_faults'])}): fix it, then CLEAR",
                       EXIT_FAILURE)
    # the robot on the floor: a sample whose cells carry less than 30 % of the weight (held, on a
    # stand, a foot off the floor by hand) says nothing of the gains
    w_mn = cal.ROBOT.total_mass_g * cal.ROBOT.g_mm_s2 / 1000.0
    use = [r for r in samples if r["sensors"] & 2 and sum(r["cell_mn"]) >= 0.3 * w_mn]
    fv = [cal.vertical_specific_force_mm_s2(r["imu_raw"], r["roll_bam16"], r["pitch_bam16"])
          if r["est_flags"] & est.F_ATTITUDE else cal.ROBOT.g_mm_s2 for r in use]
    try:
        return cal.fit_gains([r["counts"] for r in use], fv)
    except cal.CalibrationError as e:
        raise CliError(f"calibrate soles: {e}; nothing changed", EXIT_FAILURE) from None


@calibrate_group.command("soles", epilog=EXIT_CODES_DOC)
@click.option("--steps", type=click.IntRange(2, 8), default=4, show_default=True, help="slow steps in place")
@click.option("--period", "period_s", type=click.FloatRange(2.0, 5.0), default=3.0, show_default=True,
              help="seconds a step (slow: the floor then carries the weight, not impacts)")
@click.option("--persist", is_flag=True, help="store the gains in the EEPROM (SAVE_PARAMS)")
@click.option("--write", "write_path", type=click.Path(dir_okay=False), default=None,
              help="also write the gains as an [app] table to this TOML file")
@port_options
def calibrate_soles(steps: int, period_s: float, persist: bool, write_path: str | None, port: str | None,
                    timeout_s: float) -> None:
    """Fit each sole cell's gain: the robot stands, then steps slowly in place (on each foot in turn)
    while the cells' sum is compared with its weight; the gains go to [app] sole_gain_0..7.

    Stand the robot on a flat floor, free (nothing else touching it), torque off; it stands up,
    walks its steps in place and stops. The device's gait group is restored after."""
    with session(port, timeout_s) as s:
        r = s.request("GET_SENSORS", "sensors")[1]
        if not r["sensors"] & 2:
            raise CliError("calibrate soles: the firmware has no soles wired (SENSORS.sensors bit 1)", EXIT_FAILURE)
        click.echo(f"calibration walk: 2 s standing, {steps} steps in place of {period_s:g} s", err=True)
        samples = collect(s, steps, period_s)
        fit = fit_samples(samples)
        names = field_names("app")
        a = GROUP_ORDER.index("app")
        app = list(s.request("GET_PARAMS", "read the app group", group=a)[1]["values"])
        for c, v in enumerate(fit.permille()):
            app[names.index(f"sole_gain_{c}")] = v
        s.request("SET_PARAMS", "set the gains", group=a, count=len(app), values=app)
        for c in range(8):
            click.echo(f"sole_gain_{c} = {fit.permille()[c]:>4}   # {SOLE_WHERE[c]}: {fit.gains[c]:.3f} +- "
                       f"{fit.gain_se[c]:.3f}, loaded in {int(fit.loaded[c])} of {fit.samples} samples")
        click.echo(f"fit: {fit.samples} samples, the cells' sum against the weight {100 * fit.residual_rms:.2f} % rms")
        if persist:
            s.request("SAVE_PARAMS", "persist (SAVE_PARAMS)")
            click.echo("stored in the parameter store (EEPROM)")
        else:
            click.echo("in RAM only (--persist stores them)")
        if write_path:
            text = "[app]\n" + "".join(f"sole_gain_{c} = {v}\n" for c, v in enumerate(fit.permille()))
            Path(write_path).write_text(text, encoding="utf-8")
            click.echo(f"wrote {write_path}")
