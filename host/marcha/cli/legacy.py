"""`marcha legacy`: stream a joint trajectory CSV in the source's serial format (spec section 4)."""
from __future__ import annotations

import time

import click
import serial
from tqdm import tqdm

from marcha.device import legacy as lg
from marcha.cli.common import EXIT_CODES_DOC, EXIT_LINK_LOST, EXIT_INTERRUPTED, CliError, open_serial


@click.command("legacy", epilog=EXIT_CODES_DOC)
@click.argument("trajectory", type=click.Path(dir_okay=False))
@click.option("--port", "-p", help="serial port of the robot (required unless --dry-run)")
@click.option("--baud", default=115200, show_default=True, help="baud rate (ignored by USB serial)")
@click.option("--rate", "rate_hz", default=50.0, show_default=True, type=float,
              help="updates per second (one command per servo each); the CSV is interpolated to it")
@click.option("--units", type=click.Choice(lg.UNITS), default="deg", show_default=True,
              help="CSV values: joint degrees, joint radians, or legacy degrees 0..180")
@click.option("--map", "map_path", type=click.Path(dir_okay=False),
              help="TOML servo map ([servo.ID] centre_deg, sign); default centre 90, sign +1")
@click.option("--repeat", default=1, show_default=True, type=click.IntRange(1, 10000),
              help="play the trajectory this many times")
@click.option("--dry-run", is_flag=True, help="print the commands (one update per line) instead of sending")
@click.option("--switch/--no-switch", default=True, show_default=True,
              help="marcha firmware: handshake and switch it to legacy mode first, back to frames after "
                   "(a zero byte); --no-switch for a firmware that speaks only the legacy lines")
@click.option("--timeout", "timeout_s", default=2.0, show_default=True, type=float,
              help="seconds to wait for each reply (with --switch)")
def legacy(trajectory, port, baud, rate_hz, units, map_path, repeat, dry_run, switch, timeout_s) -> None:
    """Stream TRAJECTORY.csv as legacy commands: byte ID+64, angle digits 0..180, '\\n'.

    The CSV has a time column (time_s) and one column per servo ID (9..18) or joint name
    (right_knee, left_hip_pitch, ...); see docs/usage.md. The whole file is checked before the
    port is opened; a bad value names the file, row, column, value and range, and nothing is sent.
    """
    try:
        smap = lg.load_map(map_path)
        traj = lg.load_trajectory(trajectory, units=units, servo_map=smap)
        t, ang = lg.resample(traj, rate_hz)
    except lg.LegacyError as e:
        raise CliError(str(e)) from None
    if dry_run:
        for ti, a in zip(t, ang):
            frame = lg.encode_update(traj.ids, a)
            click.echo(f"{ti:9.4f}  " + " ".join(c.decode("ascii").rstrip("\n") for c in frame.split(b"\n")[:-1]))
        return
    if not port:
        raise CliError("--port is required (or use --dry-run)")
    ser = open_serial(port, baud)
    if switch:
        _enter_legacy(ser, port, timeout_s)
    bar = tqdm(total=len(t) * repeat, unit="upd", desc="legacy", leave=False, disable=None)
    sent = {"n": 0}

    def write(b: bytes) -> None:
        ser.write(b)
        ser.flush()

    def on_update(k: int, total: int) -> None:
        sent["n"] = k
        bar.update(1)

    try:
        s = lg.stream(write, traj, rate_hz, repeat=repeat, on_update=on_update)
    except KeyboardInterrupt:
        raise CliError(f"interrupted after {sent['n']} of {len(t) * repeat} updates "
                       "(the firmware keeps re-sending the last angles)", EXIT_INTERRUPTED) from None
    except (serial.SerialException, OSError) as e:
        raise CliError(f"link lost on {port} after {sent['n']} of {len(t) * repeat} updates: {e}",
                       EXIT_LINK_LOST) from None
    finally:
        bar.close()
    try:
        click.echo(f"sent {s['updates']} updates x {s['servos']} servos ({s['bytes']} bytes) in "
                   f"{s['wall_s']:.2f} s at {rate_hz:g} Hz; worst lateness {s['worst_late_s'] * 1e3:.1f} ms")
        if switch:
            _leave_legacy(ser, port, timeout_s)
    finally:
        ser.close()


def _enter_legacy(ser, port: str, timeout_s: float) -> None:
    """HELLO, then LEGACY: the firmware reads legacy lines until a zero byte."""
    from marcha.device import link
    from marcha.cli.common import EXIT_NACK, EXIT_NO_HANDSHAKE
    client = link.Client(ser, timeout=timeout_s)
    try:
        try:
            client.hello()
        except link.LinkError as e:
            ser.close()
            raise CliError(f"no handshake on {port}: {e} (for a firmware that speaks only legacy lines "
                           "use --no-switch)", EXIT_NO_HANDSHAKE) from None
        try:
            client.request("LEGACY")
        except link.Nack as e:
            ser.close()
            raise CliError(f"legacy mode: NACK {e}", EXIT_NACK) from None
        except link.LinkError as e:
            ser.close()
            raise CliError(f"legacy mode: {e}", EXIT_NO_HANDSHAKE) from None
    finally:
        client.close()


def _leave_legacy(ser, port: str, timeout_s: float) -> None:
    """A zero byte back to frames; then the firmware's own count of accepted/rejected lines."""
    from marcha.device import link
    from marcha.device.protocol import PROTOCOL
    ser.write(b"\x00")
    ser.flush()
    time.sleep(0.05)
    client = link.Client(ser, timeout=timeout_s)
    try:
        st = client.status()
    except link.LinkError as e:
        raise CliError(f"{port}: no STATUS after leaving legacy mode: {e}", EXIT_LINK_LOST) from None
    finally:
        client.close()
    if "legacy_lines" in st:
        click.echo(f"firmware: {st['legacy_lines']} legacy lines accepted, {st.get('legacy_rejected', 0)} rejected; "
                   f"state {PROTOCOL.state_name(st['state'])}")
