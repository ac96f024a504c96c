"""The commands that talk to the firmware over the host link (docs/protocol.md):
`marcha sitl`, `info`, `upload`, `stop`, `estop`, `clear`, `torque` (`walk` is marcha.cli.walk).

`--port PORT` is a serial device (`/dev/ttyACM0`, `COM3`, a pty of the SITL) or `sitl`, which
starts a SITL firmware for the command and stops it afterwards (marcha.cli.session). Every failure
exits non-zero with a one-line reason on stderr (codes in marcha.cli.common).
"""
from __future__ import annotations

import contextlib
import math
import time

import click
import serial

from marcha.cli.common import EXIT_CODES_DOC, EXIT_FAILURE, EXIT_LINK_LOST, EXIT_NACK, EXIT_NO_PORT, EXIT_TIMEOUT, CliError
from marcha.cli.session import (PortBusy, Session, fw_version, holder_status, port_options, read_params, session,
                                sitl_process, user_values)
from marcha.device import link
from marcha.device import codec
from marcha.device.protocol import PROTOCOL, cycles_unit
from marcha.device.portlock import PortLock, describe_holder
from marcha.gait.paramfile import GROUP_ORDER, ParamFile, c_int, defaults_param_file, field_names, load_param_file


# ---------------------------------------------------------------- sitl
@click.command("sitl", epilog=EXIT_CODES_DOC)
@click.option("--seconds", type=float, default=None, help="stop after this many seconds (default: until Ctrl-C)")
@click.option("--speed", type=float, default=1.0, show_default=True,
              help="simulated seconds per real second (0 = as fast as possible)")
@click.option("--eeprom", type=click.Path(dir_okay=False), default=None,
              help="EEPROM file (default build/native/sitl_eeprom.bin)")
@click.option("--physics", "physics", is_flag=True, default=False,
              help="the physics world behind the servo bus (marcha.physics.bridge over the lockstep interface; "
                   "deterministic clock)")
@click.option("--physics-cmd", default=None, metavar="CMD",
              help="another lockstep physics server to start instead (docs/physics.md, \"Lockstep interface\")")
def sitl_cmd(seconds: float | None, speed: float, eeprom: str | None, physics: bool, physics_cmd: str | None) -> None:
    """Start the SITL firmware and print the port to use with --port; Ctrl-C stops it."""
    with sitl_process(speed, eeprom, physics=physics_cmd or (True if physics else None)) as proc:
        click.echo(proc.path)
        world = f", physics: {proc.physics}" if proc.physics else ", kinematic servos"
        click.echo(f"SITL running (pid {proc.proc.pid}, speed {speed:g}{world}); use: marcha info --port {proc.path}"
                   "  (Ctrl-C stops it)", err=True)
        try:
            deadline = None if seconds is None else time.monotonic() + seconds
            while deadline is None or time.monotonic() < deadline:
                if proc.proc.poll() is not None:
                    raise CliError(f"the SITL exited with code {proc.proc.poll()}", EXIT_FAILURE)
                time.sleep(0.1)
        except KeyboardInterrupt:
            click.echo("stopping the SITL", err=True)


# ---------------------------------------------------------------- info
@click.command("info", epilog=EXIT_CODES_DOC)
@port_options
def info(port: str | None, timeout_s: float) -> None:
    """Handshake, firmware and protocol version, state, stored parameters, servo status.

    While another marcha process holds the port (a running `marcha walk`), nothing is sent: it
    prints what that process last saw (read-only) and leaves its walk alone."""
    with contextlib.ExitStack() as stack:
        try:
            s = stack.enter_context(session(port, timeout_s))
        except PortBusy as b:
            click.echo(f"port {port} is in use by {describe_holder(b.holder)}: read-only, nothing was sent to the "
                       f"device (one process reads a port at a time)")
            if b.holder.get("state"):
                click.echo(f"its last status{holder_status(b.holder)}")
            if b.holder.get("end"):
                click.echo(f"its walk ended: {b.holder['end']}")
            click.echo("`marcha stop` / `marcha estop` act on it from here; `marcha info` again once it has ended")
            return
        _info(s)


def _info(s: Session) -> None:
    h = s.hello
    click.echo(f"port {s.port_name if not s.sitl else f'sitl ({s.sitl.path})'}: marcha firmware "
               f"{fw_version(h['firmware_version'])}, protocol {h['protocol_version']} "
               f"(host speaks {PROTOCOL.version}), servo tick {h['tick_hz']} Hz, "
               f"max payload {h['max_payload']} B")
    seq = h.get("store_seq", 0)
    click.echo(f"parameter store: {PROTOCOL.store_status_name(h['store_status'])}"
               + (f" (save number {seq})" if seq and h["store_status"] in (0, 3) else ""))
    click.echo(f"LOG.cycles count {cycles_unit(h)[1]}: {h['cycles_hz']} per second")
    st = s.request("GET_STATUS")[1]
    click.echo(f"state {PROTOCOL.state_name(st['state'])}, torque {'on' if st['torque'] else 'off'}, "
               f"step {st['step']}, steps planned {st['steps_planned']}, plans late {st['plans_late']}, "
               f"ticks {st['ticks']}, worst tick lateness {st['tick_late_max_us']} us, "
               f"bad frames received {st['rx_errors']}, LOG records of the last walk {st['log_seq']} "
               f"({st['log_dropped']} dropped: host link full)")
    if st.get("end_reason"):
        click.echo(f"the last walk ended: {end_reason_text(st)}")
    if st.get("alarm_id"):
        click.echo(f"{link.alarm_text(st['alarm_id'], st['alarm_error'])}: PLAN and START are refused until "
                   "`marcha clear` recovers it (it cannot while the servo is still too hot or overloaded)")
    for g, vals in read_params(s).items():
        click.echo(f"[{g}] ({len(vals)} values)")
        for name, v, unit in user_values(g, vals):
            click.echo(f"  {name:<18} {v:>12} {unit}".rstrip())
    _servo_table(s, st)


def _servo_table(s: Session, st: dict) -> None:
    f = s.request("GET_SERVOS", "servo status")[1]
    if any(r == 1 and v == 0 for r, v in zip(f["result"], f["voltage_dv"])):
        # just booted (a servo not read yet): one round of the schedule reads each servo once (10 ticks)
        time.sleep(0.3)
        f = s.request("GET_SERVOS", "servo status")[1]
    click.echo("servos (last round-robin status read of each; position/goal in AX units, 512 = centre):")
    click.echo(format_servos([link.servo_entry(f, j) for j in range(len(f["id"]))]))
    click.echo("last fault: " + ("none" if not st["fault_id"] else
                                 f"servo {st['fault_id']} code {st['fault_code']}"))


def format_servos(rows: list[dict]) -> str:
    """The servo status table of `marcha info`: one line per servo (joint order: right q1..q5, left q1..q5)."""
    head = f"{'ID':>3}  {'joint':<8} {'position':>8} {'goal':>5} {'voltage':>8} {'temp':>6}  {'error bits':<24} last read"
    lines = [head]
    for j, e in enumerate(rows):
        joint = f"{'right' if j < 5 else 'left'} q{j % 5 + 1}"
        goal = "-" if e["goal"] is None else str(e["goal"])
        errors = ", ".join(e["errors"]) if e["errors"] else "-"
        lines.append(f"{e['id']:>3}  {joint:<8} {e['position']:>8} {goal:>5} {e['voltage_dv'] / 10:>6.1f} V "
                     f"{e['temperature_c']:>4} C  {errors:<24} {e['result_name']}")
    return "\n".join(lines)


# ---------------------------------------------------------------- upload
def set_group(s: Session, group: int, vals: list[int], what: str, msg: str = "SET_PARAMS",
              nothing: str = "nothing changed") -> None:
    """SET_PARAMS (or STAGE_PARAMS); a NACK naming a field is reported in the field's user units."""
    g = GROUP_ORDER[group]
    try:
        s.client.request(msg, group=group, count=len(vals), values=vals)
        return
    except link.Nack as e:
        f = e.fields
        reason = PROTOCOL.reason_name(f["reason"])
        names = field_names(g)
        if f["reason"] in (PROTOCOL.nack["RANGE"], PROTOCOL.nack["PARAM"]) and f["field"] < len(names):
            name = names[f["field"]]
            v, lo, hi, unit = _user(g, f["field"], f["value"]), _user(g, f["field"], f["min"]), \
                _user(g, f["field"], f["max"]), _unit(g, f["field"])
            raise CliError(f"{what}: NACK {reason}: the firmware rejected {g}.{name} = {v}{unit} "
                           f"(allowed {lo}..{hi}{unit}); {nothing}", EXIT_NACK) from None
        raise CliError(f"{what}: NACK {e}; {nothing}", EXIT_NACK) from None
    except link.LinkError as e:
        raise CliError(f"{what}: {e} within {s.client.timeout:g} s", EXIT_TIMEOUT) from None
    except (serial.SerialException, OSError) as e:
        raise CliError(f"{what}: link lost: {e}", EXIT_LINK_LOST) from None


def _user(group: str, index: int, c: int) -> str:
    if group == "app":
        return str(c)
    from marcha.gait import params as P
    sp = P.SPECS[group][index]
    v = sp.from_c(c_int(group, index, c))
    return f"{round(v, max(0, int(math.floor(math.log10(sp.c_scale))))):g}" if isinstance(v, float) else str(v)


def _unit(group: str, index: int) -> str:
    if group == "app":
        u = PROTOCOL.app_params[index].get("unit", "")
    else:
        from marcha.gait import params as P
        u = P.SPECS[group][index].unit
    return "" if u in ("", "1") else f" {u}"


def set_all(s: Session, wire: dict[str, list[int]], what: str) -> None:
    """STAGE_PARAMS every group, then COMMIT_PARAMS: the firmware applies the set whole or not at all.
    A NACK names the group, the field (in its user units) and the allowed range."""
    for i, g in enumerate(GROUP_ORDER):
        set_group(s, i, wire[g], f"{what} [{g}]", msg="STAGE_PARAMS",
                  nothing="nothing changed (no group was applied)")
    try:
        s.client.request("COMMIT_PARAMS")
    except link.Nack as e:
        f = e.fields
        g = GROUP_ORDER[f["field"] - 248] if 248 <= f["field"] < 248 + len(GROUP_ORDER) else "?"
        raise CliError(f"{what}: NACK {PROTOCOL.reason_name(f['reason'])}: the firmware did not commit the set "
                       f"(group [{g}] not staged); nothing changed", EXIT_NACK) from None
    except link.LinkError as e:
        raise CliError(f"{what}: COMMIT_PARAMS: {e} within {s.client.timeout:g} s", EXIT_TIMEOUT) from None
    except (serial.SerialException, OSError) as e:
        raise CliError(f"{what}: link lost: {e}", EXIT_LINK_LOST) from None


def upload_file(s: Session, pf: ParamFile, persist: bool = False) -> list[str]:
    """Send every group of a validated file as one staged set (the firmware applies all or none),
    read each back and compare, and with `persist` store the verified set in the EEPROM
    (SAVE_PARAMS); returns report lines."""
    wire = pf.check_firmware().wire_values()     # nothing is sent for a value the firmware refuses
    lines = []
    keep = pf.calibration_unset()
    if keep:   # the robot's calibration (`marcha calibrate soles`) stays unless the file sets it
        names = field_names("app")
        dev = list(s.request("GET_PARAMS", "read the device's calibration", group=GROUP_ORDER.index("app"))[1]["values"])
        if len(dev) == len(names):
            for n in keep:
                wire["app"][names.index(n)] = dev[names.index(n)]
            lines.append(f"[app] {len(keep)} calibration values kept as the device has them ({', '.join(keep[:2])}"
                         f"{', ...' if len(keep) > 2 else ''}; set them in the file to change them)")
    set_all(s, wire, "upload")
    for i, g in enumerate(GROUP_ORDER):
        vals = wire[g]
        back = list(s.request("GET_PARAMS", f"read back [{g}]", group=i)[1]["values"])
        if back != vals:
            diff = [f"{n}: sent {a}, read {b}" for n, a, b in zip(field_names(g), vals, back) if a != b]
            if len(back) != len(vals):
                diff.append(f"sent {len(vals)} values, read {len(back)}")
            raise CliError(f"verify [{g}] failed: " + "; ".join(diff[:3]), EXIT_FAILURE)
        lines.append(f"[{g}] {len(vals)} values uploaded and verified")
    if persist:
        s.request("SAVE_PARAMS", "persist (SAVE_PARAMS)")
        lines.append("stored in the parameter store (EEPROM): it survives a restart")
    else:
        lines.append("in RAM only: a restart brings back the stored parameters (--persist stores them)")
    return lines


@click.command("upload", epilog=EXIT_CODES_DOC)
@click.argument("params_file", metavar="[PARAMS]", required=False, type=click.Path(dir_okay=False))
@click.option("--persist", is_flag=True,
              help="after the read-back, store the set in the firmware's EEPROM (survives a restart)")
@click.option("--defaults", "use_defaults", is_flag=True,
              help="upload the default parameters (without PARAMS), or allow a PARAMS file that sets no field")
@port_options
def upload(params_file: str | None, persist: bool, use_defaults: bool, port: str | None, timeout_s: float) -> None:
    """Validate PARAMS (TOML or JSON), upload it, read it back and verify.

    Every field of every group is checked with the firmware's rules before the port is opened; on
    any error nothing is sent. All groups go in one message that the firmware applies whole or not
    at all. A file that sets no field (every value a default) is refused unless --defaults is given.
    The uploaded set is used in RAM (the next plan uses it); only with --persist does the firmware
    store it in its EEPROM parameter store so that it survives a restart.
    """
    if params_file is None:
        if not use_defaults:
            raise CliError("upload: give a PARAMS file, or --defaults to upload the default parameters")
        pf = defaults_param_file()
    else:
        pf = load_param_file(params_file)
        if pf.fields_set == 0 and not use_defaults:
            raise CliError(f"upload: {params_file} sets no field: uploading it would reset every group to its "
                           "defaults; give --defaults to do that")
    pf = pf.check_firmware()                              # raises before anything is opened
    with session(port, timeout_s) as s:
        for line in upload_file(s, pf, persist):
            click.echo(line)
    click.echo(f"{params_file or 'defaults'}: uploaded")


# ---------------------------------------------------------------- simple commands
def end_reason_text(st: dict) -> str:
    """STATUS.end_reason in words."""
    r = PROTOCOL.end_reason_name(st.get("end_reason", 0))
    return {"WALK_DONE": "all steps played (walk done)",
            "STOP": "a STOP command (from this or another process)",
            "LINK_LOST": "the firmware lost the host link (no frame within link_timeout_ms)",
            "ESTOP": "an ESTOP command (emergency stop)",
            "ESTOP_INPUT": "the hardware e-stop input (emergency stop)",
            "FAULT": f"servo {st.get('fault_id', 0)} fault 0x{st.get('fault_code', 0):02X}"
                     + (f" ({PROTOCOL.servo_results[st['fault_code']]})"
                        if 0 < st.get("fault_code", 0) < len(PROTOCOL.servo_results) else "")}.get(r, r)


ESTOP_SEQ = 0xE5          # the seq of `marcha estop`'s frame (any value: the firmware obeys ESTOP without a session)
STOP_SEQ = 0x5D           # the seq of `marcha stop`'s frame, likewise
ESTOP_ACK_WINDOW_S = 0.3  # how long `marcha estop` reads for its ACK: the firmware ACKs within a poll (ms); while
                          # we read, we take bytes a walk on the same port waits for, so we read only this long


def send_estop(ser, timeout_s: float) -> bool:
    return send_direct(ser, "ESTOP", ESTOP_SEQ, timeout_s)


def send_direct(ser, name: str, seq: int, timeout_s: float) -> bool:
    """Write one ESTOP frame at once (no handshake: the firmware obeys ESTOP in every state, with or
    without a session) and wait up to timeout_s for its ACK; True when the ACK was seen.

    A pty or serial port has one reader: when another process (a running `marcha walk`) reads the
    same port, the ACK may go to it instead, and so may anything else the firmware sends while we
    read. So we read only until our ACK arrives and at most ESTOP_ACK_WINDOW_S (the walk's client
    asks again for a STATUS reply we took), and the walk's client skips the ACK meant for us
    (another seq) and sees the firmware's state ESTOP at its next status poll."""
    frame = b"\x00" + codec.encode_frame(PROTOCOL.by_name[name].id, seq)   # 0x00: ends any half frame
    ser.write(frame)
    ser.flush()
    if timeout_s <= 0:
        return False
    dec = codec.FrameDecoder()
    estop_id, ack_id = PROTOCOL.by_name[name].id, PROTOCOL.by_name["ACK"].id
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            data = ser.read(1)
            if data and ser.in_waiting:
                data += ser.read(ser.in_waiting)
        except (serial.SerialException, OSError):
            # the frame is written; another reader of the port (a running `marcha walk`) took the
            # bytes that woke us ("readiness to read but returned no data"): stop reading (the
            # bytes are that reader's), the ESTOP is unconfirmed, not lost
            return False
        if not data:
            continue
        for item in dec.feed(data):
            if isinstance(item, codec.Frame) and item.type == ack_id:
                try:
                    _, f = codec.unpack(item.type, item.payload)
                except codec.ProtocolError:
                    continue
                if f["ref_type"] == estop_id and f["ref_seq"] == seq:
                    return True
    return False


HOLDER_CONFIRM_S = 1.5    # how long stop/estop watch a busy port's holder for the state change


def write_only(path: str, port: str, name: str, seq: int) -> None:
    """One frame written to a port another process reads, without opening it as a serial port:
    pyserial's open flushes the terminal's input queue (tcflush), which would throw away bytes the
    holder has not read yet (its LOG records); a plain write-only open touches nothing but the
    output. A USB serial port (the Teensy) and a pty take it at any baud rate."""
    import os
    frame = b"\x00" + codec.encode_frame(PROTOCOL.by_name[name].id, seq)   # 0x00: ends any half frame
    try:
        fd = os.open(path, os.O_WRONLY | os.O_NOCTTY | os.O_NONBLOCK)
    except OSError as e:
        raise CliError(f"cannot open port {port}: {e.strerror or e}", EXIT_NO_PORT) from None
    try:
        os.write(fd, frame)
    except OSError as e:
        raise CliError(f"{name.lower()}: cannot write to {port}: {e.strerror or e}", EXIT_LINK_LOST) from None
    finally:
        os.close(fd)


def _direct_command(port: str | None, name: str, seq: int, timeout_s: float, done_states: set[str],
                    done_reasons: set[str]) -> tuple[bool, str]:
    """Send one STOP or ESTOP frame, without a handshake (the firmware obeys both in every state,
    with or without a session). Returns (confirmed, how).

    Port free: this process locks it, sends, reads the ACK, then a HELLO and STATUS for the state.
    Port held by another marcha process (a running `marcha walk`): the frame is written and nothing
    is read (the holder's bytes stay its own: its walk loses nothing); the holder's status file
    shows the device's state change within HOLDER_CONFIRM_S (its STATUS polls see it)."""
    from marcha.cli.common import open_serial
    if not port:
        raise CliError("no port: give --port PORT (see `marcha ports`) or --port sitl", EXIT_NO_PORT)
    with contextlib.ExitStack() as stack:
        path = port
        if port == "sitl":
            path = stack.enter_context(sitl_process()).path
        lock = PortLock(path)
        mine = lock.acquire(name.lower())
        if mine:
            stack.callback(lock.release)
        holder = None if mine else (lock.holder() or {})
        t_sent = time.time()
        if mine:
            ser = open_serial(path)
            stack.callback(ser.close)
            try:
                acked = send_direct(ser, name, seq, min(timeout_s, ESTOP_ACK_WINDOW_S))
            except (serial.SerialException, OSError) as e:
                raise CliError(f"{name.lower()}: cannot write to {port}: {e}", EXIT_LINK_LOST) from None
        else:
            write_only(path, port, name, seq)
        if mine:
            if not acked:
                return False, f"no acknowledgement within {min(timeout_s, ESTOP_ACK_WINDOW_S):g} s"
            state = ""
            try:                               # the state it is in now (this process owns the port)
                c = link.Client(ser, timeout=timeout_s)
                stack.callback(c.close)
                c.hello()
                st = c.status()
                state = f"; state {PROTOCOL.state_name(st['state'])}, torque {'on' if st['torque'] else 'off'}"
            except (link.LinkError, serial.SerialException, OSError):
                pass
            return True, f"acknowledged by the firmware{state}"
        deadline = time.monotonic() + HOLDER_CONFIRM_S
        while time.monotonic() < deadline:
            h = lock.holder()
            if h is None:                       # the holder ended (its walk is over)
                return True, "sent; the process that held the port has ended"
            if float(h.get("updated", 0)) >= t_sent and (h.get("state") in done_states or
                                                          h.get("end_reason") in done_reasons):
                return True, (f"sent; {describe_holder(holder)}, which holds the port, reports state {h.get('state')}"
                              + (f"; its walk ended: {h['end']}" if h.get("end") else ""))
            time.sleep(0.02)
        return False, (f"sent to {port}, but {describe_holder(holder)}, which holds the port, did not report the state "
                       f"change within {HOLDER_CONFIRM_S:g} s")


@click.command("estop", epilog=EXIT_CODES_DOC)
@port_options
def estop(port: str | None, timeout_s: float) -> None:
    """Emergency stop: torque off at the next tick, latched until `marcha clear`.

    Sent at once, without a handshake, so it works while another process (a running `marcha walk`)
    holds the port: the frame is written without reading the port, so that walk's link is not
    disturbed, and it ends reporting the emergency stop; its state change confirms the ESTOP here.
    Exit 0 when confirmed; 6 (unconfirmed) when the frame went out but nothing confirmed it.
    """
    ok, how = _direct_command(port, "ESTOP", ESTOP_SEQ, timeout_s, {"ESTOP"}, {"ESTOP"})
    if not ok:
        raise CliError(f"ESTOP {how}; check with `marcha info` (state ESTOP)", EXIT_TIMEOUT)
    click.echo(f"ESTOP {how}: torque off at the next tick, latched until `marcha clear`")


@click.command("stop", epilog=EXIT_CODES_DOC)
@port_options
def stop(port: str | None, timeout_s: float) -> None:
    """Stop the walk within one tick and ramp to the standing pose.

    Sent at once, without a handshake (the firmware obeys STOP in every state), so it works while
    another process (a running `marcha walk`) holds the port: written without reading the port,
    confirmed by that process's state change (STOPPING or IDLE). Exit 0 when confirmed, 6 when not.
    """
    ok, how = _direct_command(port, "STOP", STOP_SEQ, timeout_s, {"STOPPING", "IDLE"}, {"STOP"})
    if not ok:
        raise CliError(f"STOP {how}; check with `marcha info`", EXIT_TIMEOUT)
    click.echo(f"STOP {how}")


@click.command("clear", epilog=EXIT_CODES_DOC)
@port_options
def clear(port: str | None, timeout_s: float) -> None:
    """Leave ESTOP or FAULT (to IDLE; the torque stays as it is, off after an ESTOP).

    A servo whose alarm latched (overload, overheating: its Alarm Shutdown cut its torque) is
    recovered as the AX-18A e-manual says (Torque Limit rewritten); while it still reports the
    alarm (too hot, still overloaded) CLEAR is refused with the servo and its error bits, and
    PLAN / START stay refused."""
    with session(port, timeout_s) as s:
        before = s.request("GET_STATUS")[1]
        try:
            s.client.request("CLEAR")
        except link.Nack as e:
            f = e.fields
            if f["reason"] == PROTOCOL.nack.get("ALARM"):
                raise CliError(f"CLEAR refused: {link.alarm_text(f['field'], f['value'])} and still reports it after "
                               f"the e-manual's recovery (Torque Limit rewritten): let it cool down or take the load "
                               f"off, then `marcha clear` again; PLAN and START stay refused", EXIT_NACK) from None
            raise CliError(f"CLEAR: NACK {e}", EXIT_NACK) from None
        except link.LinkError as e:
            raise CliError(f"CLEAR: {e} within {s.client.timeout:g} s", EXIT_TIMEOUT) from None
        st = s.request("GET_STATUS")[1]
        click.echo(f"CLEAR accepted; state {PROTOCOL.state_name(st['state'])}, "
                   f"torque {'on' if st['torque'] else 'off'}")
        if before.get("alarm_id") and not st.get("alarm_id"):
            click.echo(f"recovered: {link.alarm_text(before['alarm_id'], before['alarm_error'])} "
                       "(Torque Limit rewritten; the servo reports no alarm)")





@click.command("torque", epilog=EXIT_CODES_DOC)
@click.argument("state", type=click.Choice(["on", "off"]))
@port_options
def torque(state: str, port: str | None, timeout_s: float) -> None:
    """Torque on or off for every servo (only while idle, ready or after a fault)."""
    with session(port, timeout_s) as s:
        s.request("TORQUE", f"torque {state}", on=1 if state == "on" else 0)
        click.echo(f"torque {state}")


