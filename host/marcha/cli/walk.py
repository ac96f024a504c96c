"""`marcha walk`: plan and walk, streaming the LOG records to CSV with a progress bar and a summary
(also the walk of `marcha demo`)."""
from __future__ import annotations

import sys
import time
from pathlib import Path

import click
import serial

from marcha.cli.common import (EXIT_CODES_DOC, EXIT_FAILURE, EXIT_INTERRUPTED, EXIT_LINK_LOST, EXIT_NACK,
                               EXIT_RECORDS_LOST, EXIT_TIMEOUT, CliError)
from marcha.cli.device import set_group, upload_file
from marcha.cli.session import Session, fw_version, port_options, session
from marcha.device import link
from marcha.device.protocol import PROTOCOL, cycles_unit
from marcha.device.logs import CsvLog
from marcha.gait.paramfile import ParamFile, field_names, load_param_file


# ---------------------------------------------------------------- walk
def _where(rec: dict | None) -> str:
    if rec is None:
        return "before the first record"
    return f"after record {rec['index']} (step {rec['step']}, instant {rec['instant']}, t = {rec['time_us'] / 1e6:.3f} s)"


def played_instants(gait_vals: list[int]) -> int:
    """Instants the firmware plays for these gait parameters: the reference grid
    (marcha.gait.reference.sample_count: start phase, k steps, the final sample) in whole windows of
    samples_per_step, as lib/app's planner cuts it."""
    from marcha.gait import params as P
    names = field_names("gait")
    n = gait_vals[names.index("samples_per_step")]
    try:
        from marcha.gait import reference as gait
        gp = P.make("gait", {sp.name: sp.from_c(v) for sp, v in zip(P.SPECS["gait"], gait_vals)})
        total = gait.sample_count(gp)
    except Exception:
        total = gait_vals[names.index("k")] * n
    return -(-total // n) * n


def walk_session(s: Session, log_path: Path, steps: int | None, pf: ParamFile | None,
                 progress: bool = True, max_s: float = 600.0, keys=None) -> dict:
    """Plan and walk on an open session, writing the log; returns a result dict (never raises on a
    dropped link or Ctrl-C: the result says how the walk ended and the log is closed).

    keys: a function returning the keys pressed since its last call (marcha.cli.keys.key_reader);
    one of ESTOP_KEYS sends ESTOP."""
    from marcha.cli.keys import ESTOP_KEYS, KEYS_HELP
    from marcha.gait import params as P
    P_STATE = PROTOCOL.state
    if pf is not None:
        upload_file(s, pf)
    gait_vals = list(s.request("GET_PARAMS", "GET_PARAMS gait", group=0)[1]["values"])
    names = field_names("gait")
    if steps is not None:
        k_spec = next(sp for sp in P.SPECS["gait"] if sp.name == "k")
        if not k_spec.min <= steps <= k_spec.max:
            raise CliError(f"--steps {steps} is outside {k_spec.min}..{k_spec.max} (gait.k)")
        gait_vals[names.index("k")] = k_spec.to_c(steps)
        set_group(s, 0, gait_vals, "set gait.k")
    k = gait_vals[names.index("k")]
    n_per_step = gait_vals[names.index("samples_per_step")]
    app = dict(zip(field_names("app"), s.request("GET_PARAMS", "GET_PARAMS app", group=2)[1]["values"]))
    every = max(1, int(app.get("log_every", 1)))
    link_ms = int(app.get("link_timeout_ms", 0))
    if link_ms > 0:       # the keep-alive well inside the firmware's link timeout: 4 in a row may be lost
        s.client.start_keepalive(min(link.KEEPALIVE_S, link_ms / 1000.0 / 5.0))
    expected = (played_instants(gait_vals) + every - 1) // every
    meta = {"port": s.port_name, "firmware": fw_version(s.hello["firmware_version"]),
            "protocol": str(s.hello["protocol_version"]), "tick_hz": str(s.hello["tick_hz"]),
            "steps": str(k), "samples_per_step": str(n_per_step), "log_every": str(every),
            "params": pf.source if pf else "as stored on the device",
            "gait_c_values": " ".join(map(str, gait_vals)),
            "app_c_values": " ".join(str(app[n]) for n in field_names("app") if n in app),
            "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    budget = _budget(s, gait_vals)
    meta["cycles_unit"] = cycles_unit(s.hello)[1]
    meta["cycles_hz"] = str(s.hello["cycles_hz"])
    meta["cycles_source"] = PROTOCOL.cycles_source_name(s.hello["cycles_source"])
    if budget:
        meta["budget_cycles"] = str(budget)
    log = CsvLog(log_path, meta)
    client = s.client
    consumed = 0
    end, code = None, 0
    bar = None
    final: dict | None = None        # the device's STATUS once the walk is over (records produced, dropped)
    sent = set()                     # what this walk itself sent to end it: "STOP", "ESTOP"
    lock = getattr(s, "lock", None)

    def drain() -> None:
        nonlocal consumed
        while consumed < len(client.logs):
            log.add(client.logs[consumed])
            consumed += 1
            if bar is not None:
                bar.update(1)
        if consumed >= 4096:         # the records are in the CSV: the client keeps none (a long walk's memory stays flat)
            del client.logs[:consumed]
            consumed = 0

    def publish(st: dict, force: bool = False, **extra) -> None:
        """What `marcha info` / `stop` / `estop` of another process read while this walk holds the port."""
        if lock is not None:
            lock.update(force=force, state=PROTOCOL.state_name(st["state"]), step=st["step"], steps=k,
                        records=log.n, end_reason=PROTOCOL.end_reason_name(st.get("end_reason", 0)), **extra)

    try:
        s.request("TORQUE", "torque on", on=1)     # the walk needs the servos holding (START refuses otherwise)
        ev0 = len(client.events)
        s.request("PLAN")
        _wait_state(s, {P_STATE["READY"]}, {P_STATE["IDLE"], P_STATE["ESTOP"], P_STATE["FAULT"], P_STATE["FALLEN"]}, 30.0, "plan",
                    events_from=ev0)
        s.request("START")
        from tqdm import tqdm
        if keys is not None and progress:
            click.echo(KEYS_HELP, err=True)
        bar = tqdm(total=expected, unit="rec", desc="walk [e/Space: ESTOP, Ctrl-C: STOP]" if keys else "walk",
                   disable=None if progress else True, file=sys.stderr, leave=False)
        t_end = time.monotonic() + max_s
        events_seen = 0
        seen: dict[str, dict] = {}
        done_states = {P_STATE["IDLE"], P_STATE["ESTOP"], P_STATE["FAULT"], P_STATE["FALLEN"]}
        last_poll = 0.0

        def note_events():
            """Record the events that arrived since the last call (the first of each kind is kept)."""
            nonlocal events_seen
            while events_seen < len(client.events):
                ev = client.events[events_seen]
                events_seen += 1
                name = PROTOCOL.event_name(ev["code"])
                seen.setdefault(name, ev)
                log.note("event", f"{name} detail {ev['detail']} value {ev['value']} t {ev['time_us']} us")

        while True:
            drain()
            note_events()
            if keys is not None and any(key in ESTOP_KEYS for key in keys()):
                sent.add("ESTOP")
                client.request("ESTOP")       # torque off at the next tick; the status poll below ends the walk
                log.note("key", "emergency stop key: ESTOP sent")
                last_poll = 0.0
            if not s.alive:
                raise serial.SerialException("the port closed")
            now = time.monotonic()
            if now - last_poll >= POLL_S:          # STATUS polls also keep the link alive
                last_poll = now
                st = client.status()
                publish(st)
                if st["state"] in done_states:
                    # every record the device sent before this STATUS arrived before it (one byte
                    # stream, decoded in order); the events that follow the state change may lag
                    time.sleep(0.05)
                    drain()
                    note_events()
                    final = st
                    end, code = _walk_end(st, seen, log, sent)
                    break
                if now > t_end:
                    sent.add("STOP")
                    client.request("STOP")
                    end, code = f"timed out after {max_s:g} s; STOP sent", EXIT_TIMEOUT
                    break
            time.sleep(0.005)
    except KeyboardInterrupt:
        drain()
        where = _where(log.last)
        try:
            client.request("STOP")
            how = "STOP sent"
        except Exception:
            how = "STOP could not be sent"
        time.sleep(0.05)
        drain()                               # records already in flight when STOP arrived
        try:
            final = client.status()
            drain()
        except Exception:
            pass
        end, code = f"interrupted {where}; {how}", EXIT_INTERRUPTED
    except link.Nack as e:
        end, code = f"NACK {e} {_where(log.last)}", EXIT_NACK
    except CliError as e:
        end, code = f"{e.message} {_where(log.last)}", e.exit_code
    except (link.LinkError, serial.SerialException, OSError) as e:
        drain()
        why = "the port closed" if not s.alive else f"{e}"
        end, code = f"link lost {_where(log.last)}: {why}", EXIT_LINK_LOST
    finally:
        if bar is not None:
            bar.close()
        rec = record_count(log.n, log.last, final)
        if end is not None and rec["lost"]:
            end = f"{end}; {rec['text']}"
            if code == 0:
                code = EXIT_RECORDS_LOST
        log.close(end or "aborted", rec)
        if lock is not None:
            lock.update(force=True, end=end or "aborted", records=log.n, lost=rec["lost"],
                        **({"state": PROTOCOL.state_name(final["state"]),
                            "end_reason": PROTOCOL.end_reason_name(final.get("end_reason", 0))} if final else {}))
    return {"records": log.n, "expected": expected, "end": end, "code": code, "path": log_path,
            "budget_cycles": budget, "last": log.last, "produced": rec["produced"], "lost": rec["lost"],
            "dropped": rec["dropped"]}


def record_count(received: int, last: dict | None, final: dict | None) -> dict:
    """How many LOG records the device produced and how many of them the host lost.

    LOG.index is numbered at the source (+1 per record produced, sent or dropped), so the device's
    final STATUS.log_seq is the count produced and STATUS.log_dropped those it dropped because its
    host link was full; produced - received also counts records lost on the wire (bad frames).
    Without a final STATUS (the link dropped) the last index received bounds it from below."""
    if final is not None:
        produced, dropped, known = int(final["log_seq"]), int(final["log_dropped"]), True
    else:
        produced, dropped, known = (int(last["index"]) + 1 if last else 0), None, False
    produced = max(produced, received)
    lost = produced - received
    text = f"{lost} of {'' if known else 'at least '}{produced} LOG records lost"
    if dropped:
        text += f" ({dropped} dropped by the device: its host link was full)"
    elif lost and known:
        text += " (not dropped by the device: lost on the link)"
    return {"received": received, "produced": produced, "produced_known": known, "lost": lost,
            "dropped": dropped, "text": text}


POLL_S = 0.02      # STATUS poll period while walking (keeps the firmware's link supervision fed)


def _walk_end(st: dict, seen: dict, log, sent: set[str] = frozenset()) -> tuple[str, int]:
    """Why a walk ended, and the exit code: the device's STATUS.end_reason (it holds the reason
    even when the EVENT saying it was lost), the events only where it says nothing (an older
    firmware). sent: what this walk itself sent to end it ("STOP", "ESTOP")."""
    state = PROTOCOL.state_name(st["state"])
    late = f"{st['plans_late']} plan(s) late"
    reason = PROTOCOL.end_reason_name(st.get("end_reason", 0))
    where = _where(log.last)
    if reason == "NONE":                       # no reason from the device: what the events say
        reason = next((r for r, ev in (("WALK_DONE", "WALK_DONE"), ("LINK_LOST", "LINK_LOST"),
                                       ("FAULT", "SERVO_FAULT"), ("ESTOP_INPUT", "ESTOP_INPUT"), ("ESTOP", "ESTOP"))
                       if ev in seen), "FAULT" if st["fault_id"] else "NONE")
        if reason == "NONE" and st["state"] == PROTOCOL.state["ESTOP"]:
            reason = "ESTOP"
    if reason == "WALK_DONE":
        return f"walk done: {log.n} records, {late}", 0
    if reason == "LINK_LOST":
        ms = seen["LINK_LOST"]["value"] if "LINK_LOST" in seen else None
        within = f"no frame within {ms} ms" if ms else "no frame within its link timeout"
        return f"the firmware lost the host link ({within}) and stopped {where}", EXIT_LINK_LOST
    if reason == "FAULT":
        return (f"servo {st['fault_id']} fault 0x{st['fault_code']:02X}{fault_name(st['fault_code'])}: walk stopped in "
                f"state {state} {where}", EXIT_FAILURE)
    if reason == "FALL":
        ev = seen.get("FALL")
        if ev is None:
            what = "a fall"
        elif PROTOCOL.fall_cause.get("TILT") == ev["detail"]:
            what = f"a fall (the torso tilted {ev['value'] / 100:.1f} deg)"
        else:
            what = f"a fall (the capture point {ev['value'] / 10:.1f} mm from the support sole)"
        return (f"{what}: walk stopped, the servos at a lowered torque limit, crouching {where}; "
                f"`marcha clear` when the robot is set up again", EXIT_FAILURE)
    if reason == "ESTOP_INPUT":
        return f"emergency stop: the hardware e-stop input {where}", EXIT_FAILURE
    if reason == "ESTOP":
        who = "" if "ESTOP" in sent else " (an ESTOP from another process: `marcha estop`)"
        return f"emergency stop{who} {where}", EXIT_FAILURE
    if reason == "STOP":
        who = "" if "STOP" in sent else " from another process (`marcha stop`)"
        return f"stopped by a STOP command{who} {where}; {late}", EXIT_FAILURE
    return f"walk ended in state {state} without WALK_DONE {where}", EXIT_FAILURE


def fault_name(code: int) -> str:
    """' (servo overload (alarm))' of a STATUS.fault_code (lib/dynamixel's result names, protocol.toml)."""
    names = PROTOCOL.servo_results
    return f" ({names[code]})" if 0 < code < len(names) else ""


def _budget(s: Session, gait_vals: list[int]) -> int | None:
    """The planner's work budget per instant, in LOG.cycles units.

    Step k+1 is planned while step k plays, so on average each instant of the next step has one
    instant period of CPU time: budget = T_us / samples_per_step x LOG.cycles per us (the unit of
    the device's HELLO_REPLY)."""
    names = field_names("gait")
    try:
        t_us, n = gait_vals[names.index("T")], gait_vals[names.index("samples_per_step")]
    except (ValueError, IndexError):
        return None
    per_us, _ = cycles_unit(s.hello)
    return int(round((t_us // max(n, 1)) * per_us)) if t_us > 0 and per_us > 0 else None


def _events_why(client, events_from: int) -> tuple[str, int]:
    """What the device's events since index events_from say about why it left a state, and the exit
    code that goes with it (every event is sent before the state changes, so it is already here)."""
    evs = {}
    for ev in client.events[events_from:]:
        evs.setdefault(PROTOCOL.event_name(ev["code"]), ev)
    if "LINK_LOST" in evs:
        return (f": the firmware lost the host link (no frame within {evs['LINK_LOST']['value']} ms) and stopped "
                f"planning", EXIT_LINK_LOST)
    if "SERVO_FAULT" in evs:
        ev = evs["SERVO_FAULT"]
        return f": servo {ev['detail']} fault {ev['value']}", EXIT_FAILURE
    if "ESTOP" in evs:
        return ": emergency stop", EXIT_FAILURE
    if "FALL" in evs:
        return ": a fall (state FALLEN; `marcha clear`)", EXIT_FAILURE
    names = [n for n in evs if n != "BOOT"]
    return (f" (events: {', '.join(names)})" if names else " (no event from the device says why)"), EXIT_FAILURE


def _wait_state(s: Session, ok: set[int], bad: set[int], timeout_s: float, what: str,
                events_from: int | None = None) -> dict:
    """Poll STATUS until a state in ok; a state in bad (IDLE too: after an ACKed PLAN the device is
    PLANNING at once, so IDLE means it gave the plan up) fails with the reason its events give."""
    deadline = time.monotonic() + timeout_s
    ev0 = len(s.client.events) if events_from is None else events_from
    while True:
        st = s.client.status()
        name = PROTOCOL.state_name(st["state"])
        if st["state"] in ok:
            return st
        if st["state"] in bad:
            why, code = _events_why(s.client, ev0)
            raise CliError(f"{what}: device went to state {name}{why}", code)
        if time.monotonic() > deadline:
            why, _ = _events_why(s.client, ev0)
            raise CliError(f"{what}: still in state {name} after {timeout_s:g} s{why}", EXIT_TIMEOUT)
        time.sleep(0.02)


@click.command("walk", epilog=EXIT_CODES_DOC)
@port_options
@click.option("--steps", type=int, default=None, help="number of steps k (default: the stored gait.k)")
@click.option("--params", "params_file", type=click.Path(dir_okay=False),
              help="upload this parameter file first (validated before anything is sent)")
@click.option("--log", "log_file", type=click.Path(dir_okay=False), default="walk_log.csv", show_default=True,
              help="CSV log of every record (written as it arrives)")
@click.option("--max-seconds", default=600.0, show_default=True, help="give up (and send STOP) after this")
def walk(port, timeout_s, steps, params_file, log_file, max_seconds) -> None:
    """Plan and walk; stream the log records to CSV with a progress bar. Ctrl-C sends STOP; the key
    e or Space sends ESTOP (torque off, latched until `marcha clear`); the bar shows the keys.

    A dropped link keeps every record received so far and says where it stopped.
    """
    from marcha.cli.keys import key_reader
    pf = load_param_file(params_file).check_firmware() if params_file else None
    with session(port, timeout_s) as s, key_reader() as keys:
        r = walk_session(s, Path(log_file), steps, pf, max_s=max_seconds, keys=keys)
    _report_walk(r)


def _report_walk(r: dict) -> None:
    from marcha.device import logs, log_report
    lost = f", {r['lost']} lost" if r.get("lost") else ""
    click.echo(f"log: {r['path']} ({r['records']} of {r['expected']} records{lost})")
    if r["records"]:
        from marcha.cli.plot import planned_angles_for_log, polygons_for_log
        log = logs.read_log(r["path"])
        q, q_note = planned_angles_for_log(log)
        for line in log_report.format_summary(log_report.summary(log, polygons_for_log(log), budget_cycles=r["budget_cycles"],
                                                     q_rad=q, q_note=q_note)):
            click.echo(line)
    if r["code"]:
        raise CliError(r["end"], r["code"])
    click.echo(r["end"])
