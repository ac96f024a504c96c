"""docs/protocol.md from data/protocol.toml: the framing, the codes and every message's fields, with
LOG's size on the wire and the stream's rate (log_link_figures)."""
from __future__ import annotations

import tomllib

from marcha.device.codec import CRC_SIZE, HEADER_SIZE, encode_frame
from marcha.device.protocol import PROTOCOL, PROTOCOL_FILE, Protocol
from marcha.gait.paramfile import app_param_range
from marcha.codegen.protocol_c import HEADER_NOTE


# ------------------------------------------------------------------ docs/protocol.md
_DOC_HEAD = """# marcha host link protocol

<!-- {note} -->

The host tool (or any client) talks to the firmware, on the Teensy over USB serial or to the SITL
over its pseudo-terminal, with small framed binary messages. The message layouts below are the
ONE definition in `host/marcha/data/protocol.toml`; the C side (`lib/host_link/include/host_link_msgs.h`,
`lib/host_link/src/host_link_msgs.c`) and this page are generated from it, and `host/marcha/device/protocol.py`
reads it at run time for the Python codec (`host/marcha/device/codec.py`) and client
(`host/marcha/device/link.py`). C and Python share the test vectors `test/vectors/host_link_vectors.h`.

## Framing

```
COBS( type u8 | seq u8 | len u8 | payload[len] | crc16 u16 big-endian ) 0x00
```

- **COBS** (consistent overhead byte stuffing) removes every zero byte from the frame; `0x00` ends
  a frame. A receiver that lost sync waits for the next `0x00`; a run of `0x00` is harmless (the
  host may send one to flush a half-received frame).
- **type**: message type (table below; bit 7 set = device to host).
- **seq**: sequence number chosen by the sender (the host increments it per command); replies
  (ACK, NACK, HELLO_REPLY, PARAMS, STATUS, SERVOS) name the command they answer in `ref_seq` / their own `seq`.
- **len**: payload length, at most {max_payload} bytes. Must equal the decoded size minus 5.
- **crc16**: {crc} (poly 0x1021, init 0xFFFF, not reflected, no final xor; check value of
  `123456789` = 0x29B1) over type, seq, len and the payload. Python computes it with the standard
  library's `binascii.crc_hqx(data, 0xFFFF)`; COBS comes from the `cobs` package.
- A field `type[N]` is a fixed array of N elements (each range-checked); `type[]` a variable array
  after its count field (last in its message).
- Integers are little-endian, packed without padding; lengths in um, times in us, angles in bam32
  (2^32 = one turn) unless a field says otherwise.
- The largest frame on the wire is `HL_MAX_WIRE` = {max_wire} bytes (`lib/host_link/include/host_link_config.h`).

## Connection

1. The host sends `HELLO` with protocol version {version}. The device answers `HELLO_REPLY` (its
   version, firmware version, the number of values of each parameter group, the tick rate, the
   parameter store status and the unit of `LOG.cycles`: `cycles_hz` counts per second and
   `cycles_source`, table below), or `NACK VERSION` with its own version in `value`. Every command but
   `ESTOP` and `STOP` is refused with `NACK NOT_CONNECTED` before a successful `HELLO`; `ESTOP` and
   `STOP` are obeyed in every state, with or without a handshake (`marcha estop` sends `ESTOP` alone,
   without a `HELLO`). A `HELLO` in the middle of a connection never drops it: one of our version
   re-handshakes (the state, a running walk and the parameters go on; a staged parameter set is
   emptied), one of another version is refused with `NACK VERSION` and the connection stays open.
   **A lost reply is asked for again by its sequence number.** A host that gets no reply in time
   sends the same frame again, same `seq`. The device keeps the type and seq of the last command
   it answered with ACK or NACK (since the last `HELLO`) and that answer: the same frame again is
   answered again, the same ACK or NACK, without being done twice (a repeated `START` does not
   restart the walk, a repeated `COMMIT_PARAMS` does not find the staging emptied, a repeated
   `SAVE_PARAMS` does not write the EEPROM again). Queries (`HELLO`, `GET_PARAMS`, `GET_STATUS`,
   `GET_SERVOS`) are answered afresh; `STOP` and `ESTOP` are always done and do not touch the
   remembered command. The host tool waits 0.25 s for a reply before it asks again, up to its
   `--timeout` (`marcha.device.link.Client`).
2. Parameters: `GET_PARAMS group` -> `PARAMS`; `SET_PARAMS group count values[]` replaces the whole
   group in RAM. The device validates the group as a whole (ranges and the cross-field rules of
   `host/marcha/data/params.toml` through `gait_params_check`), then ACKs; on any failure it answers
   `NACK PARAM` (field = parameter index, value, min, max) and **nothing changes**. The set is not
   stored: `SAVE_PARAMS` writes the whole current record (all groups) to the EEPROM store, ACK or
   `NACK STORE` (the store keeps its previous record). Without it a restart brings back the
   stored parameters (protocol version 2; in version 1 every SET_PARAMS was stored).
   A whole set is applied whole or not at all with `STAGE_PARAMS` (one per group, validated like
   `SET_PARAMS`, nothing applied; a refused group empties the staging) and then `COMMIT_PARAMS`,
   which applies every group at once once all of them are staged, else `NACK PARAM` with
   `field` = 248 + the first group not staged and nothing changes. `marcha upload` does this, after
   checking every group on the host with the same rules (the gait rules are mirrored and
   vector-tested, `firmware_max` of params.toml, the app group's `min`..`max` / `off` of
   protocol.toml, from which the firmware's `hl_app_params_check` is generated).
   Groups: {groups}. Values are int32 on the wire (u32 fields such as the GA seed carry their bit
   pattern). A 32-bit field that does not fit its C type is a range error.
3. `PLAN` (state IDLE or READY) plans the first step -> PLANNING -> READY. `START` (READY, torque on)
   plays it while the next step is planned in slices between servo ticks; each played instant
   produces one `LOG` record (every `log_every`-th). Records are numbered at the source: `LOG.index`
   counts from 0 at `START` and grows by one for every record produced, whether it was sent or
   dropped. The device never blocks its servo tick on the host link: when its transmit buffer has
   no room for a whole frame it drops the record and counts it in `STATUS.log_dropped` (since
   `START`); `STATUS.log_seq` is the number of records produced (the next index). A host therefore
   sees every loss: a gap in `index`, and at the end `log_seq` minus the records it received
   (`marcha walk` reports them and exits 8). `STOP` ramps to the standing pose from the next tick;
   `ESTOP` switches the torque off at the next tick and latches until `CLEAR`.
4. Link supervision: while PLANNING, READY or WALKING, no accepted host frame for `link_timeout_ms`
   (app parameter, 0 = off) sends `EVENT LINK_LOST` and stops (a walk ramps to standing, then IDLE).
   Accepted = a host-to-device type with a payload of the right size and fields in range that is
   `ESTOP`, `STOP`, a `HELLO` of this protocol version, or any command after a successful `HELLO`
   (also one then refused for the state or its parameters). A frame refused at the COBS, length,
   CRC, type, payload size or field range level, or before the handshake, does not renew the
   timer: a stray sender of junk frames cannot keep a walk of a dead host going. A host keeps the
   link alive with any accepted frame; `KEEPALIVE` is the one made for it (no answer, so nothing
   for the host to wait for). The host tool sends it on a timer of its own, every 0.2 s or a fifth
   of `link_timeout_ms` if shorter, whatever happens to its replies, so one lost reply (or
   one taken by another process reading the same port) never costs the walk its link.
   Why the last walk ended is `STATUS.end_reason` (table below), set when it ends and kept until
   the next `PLAN`: a host that lost the `EVENT` saying why still reads it.
   `GET_SERVOS` -> `SERVOS` in every state (after `HELLO`): per joint the servo ID, present
   position, last goal written, voltage, temperature, error bits and the result of the last
   READ of the bus schedule (its status round-robin, one servo a tick; its position every tick once the
   servos' return delay is 0). The bit and result names are
   `servo_error_bits` / `servo_results` of protocol.toml (= lib/dynamixel's names).
5. `LEGACY` switches the byte stream to the source's line protocol (spec section 4): per servo one
   byte `ID + 64`, the goal angle as 1..3 ASCII digits (0..180 degrees; 90 = the joint's zero
   pose), `\\n`. The angle is clamped to the joint limits and sent with every servo tick (the last
   angles are re-sent while idle) to the servos that received one; a servo that received none since
   entering legacy mode is not written at all (an AX-18A goal write turns its torque on). Likewise no
   goal is written to any servo while the torque is off. A malformed line (unknown ID, not digits, > 180, too long) is
   counted in `STATUS.legacy_rejected` and moves nothing. A `0x00` byte returns to framed messages.
   The SITL can also boot in legacy mode (`--legacy`).

## Rejections (NACK)

Every bad frame and every refused command is answered with `NACK {{ref_type, ref_seq, reason,
field, value, min, max}}`. A frame that failed COBS decoding, its length or its CRC (FRAMING,
LENGTH of the frame itself, CRC) is answered with `ref_type` = 0 (no message type) and `ref_seq` = 0:
nothing of it is trusted, so no sequence number is derived from garbage; the host skips such a NACK
when it waits for the reply to a command (its own frame then times out). Every other NACK names the
frame's own type and seq, which its CRC checked. Replies (HELLO_REPLY, PARAMS, STATUS, SERVOS) carry
the seq of the command they answer. `STATUS.rx_errors` counts every refused frame: those refused at
the framing, length or CRC level, by type (unknown, or a device-to-host type), by payload size or
field range, and commands before the handshake (NOT_CONNECTED); commands refused for the state or
their parameters are good frames and are not counted.

A servo whose alarm latched (its Alarm Shutdown register, factory 0x24: overload or overheating,
switched its torque off by setting Torque Limit to 0; docs/firmware.md "Servo alarms") blocks
`PLAN` and `START` with `NACK ALARM` (`field` = the servo ID, `value` = its error bits when it
latched; also `STATUS.alarm_id` / `alarm_error`) until `CLEAR` recovers it as the AX-18A e-manual
says: Torque Limit rewritten from Max Torque, then the servo's status read again. A servo that
still reports the alarm (still hotter than its limit, still overloaded) keeps it latched: `CLEAR`
answers `NACK ALARM` and the device stays in FAULT.

The hardware e-stop input (docs/firmware.md) sends `EVENT ESTOP_INPUT` (detail/value 1 when its stop
level has held for the debounce time and ESTOP latched, detail 0 when it is released); `CLEAR` is
refused with `NACK ESTOP_INPUT` while the input is still at its stop level.

| reason | code | meaning |
|---|---|---|
{nack_rows}

## States

| state | code |
|---|---|
{state_rows}

## Why a walk ended (`STATUS.end_reason`)

| reason | code | meaning |
|---|---|---|
{end_rows}

## Events (`EVENT.code`)

| event | code |
|---|---|
{event_rows}

## Sensor faults (`EVENT SENSOR_FAULT.value`, `STATUS.imu_fault`)

`EVENT SENSOR_FAULT` names the sensor in `detail` (0 the IMU; 1..8 sole channel 0..7; 9 / 10 the
right / left foot; 11 the soles' ADC) and the reason in `value`; a fault latches (the sensor's
figures are then not used: their `est_flags` bits stay clear) until CLEAR re-initializes it, which
sends the event again with value 0 when the sensor works again.

| reason | code | meaning |
|---|---|---|
{sensor_fault_rows}

## Falls (`EVENT FALL.detail`, state `FALLEN`)

With the IMU's attitude valid, the firmware watches for a fall while it plans, stands ready, walks or
stops: the torso's roll or pitch beyond `[app] fall_tilt_deg`, or the estimated capture point farther
than `fall_cp_mm` from the support sole. It then stops the walk, lowers every servo's Torque Limit to
`fall_torque_pct` of the maximum, crouches the legs (each sole 20 mm closer to the hip) over
`stop_ramp_ms`, sends `EVENT FALL` (the cause below; the value the tilt in 0.01 deg or the distance in
0.1 mm) and enters `FALLEN`, which only `CLEAR` leaves (the Torque Limit back at its maximum, state
IDLE); `ESTOP` still turns the torque off.

| cause | code | meaning |
|---|---|---|
{fall_rows}

## What LOG.cycles counts (`HELLO_REPLY.cycles_source`)

`LOG.cycles` is the planner's work for an instant on the device's own counter; `HELLO_REPLY.cycles_hz`
says how many counts make one second, so a budget of one instant period `T_us / samples_per_step`
is `T_us / samples_per_step x cycles_hz / 10^6` counts.

| source | code | meaning |
|---|---|---|
{cycles_rows}

## LOG: the played instant's joint angles and the played ZMP

`LOG.q_bam16` carries the instant's ten joint angles (right q1..q5, left q1..q5) in signed bam16
(65536 = one turn, 1 = 0.0055 deg), the planner's bam32 angles rounded to the nearest: the goals the
servo ticks interpolate between (`lib/app` `send_log`), before the sag feedback's per-tick
correction. From them and the logged CoM the host computes the multi-body ZMP of the trajectory the
servos receive (`marcha.device.log_zmp.played_zmp`, docs/usage.md "Played ZMP and planned acceleration"):

- The hip is not logged: the links hang from the hip without rotation, so the planned hip is the
  logged CoM (that of the planned pose) minus the CoM of the joints' pose about the hip
  (`marcha.device.log_zmp.hips_mm`, marcha.model.kinematics); on a SITL walk it is the planned hip
  within 0.01 mm (host/tests/test_sitl.py).
- With `[app] sag_ff` > 0 the planner adds the sag feed-forward's offsets to its instants in place
  and keeps no copy of the planned angles (RAM: a copy is 40 bytes an instant), so `q_bam16` are the
  goals `g = q + dq(q)`. The played figure the project reports is of the plan, so the host takes
  the offsets off with the feed-forward's model (`marcha.cli.plot.planned_angles_for_log`,
  `marcha.optimize.sag`): `q = g - gain dq(q, hip(q), support)` by fixed-point iteration from
  `q = g`, needing the walk's `[app]` values (the walk log's `app_c_values`); records played late
  (the reference pose, flag bit 2) carry no offsets. On the SITL it gives the planned angles
  within 0.01 deg, as with sag_ff 0.

## LOG: the state estimate

From protocol 6 each record also carries the state estimate (lib/estimator, docs/sensors.md) at the
servo tick it was sent: `est_flags` (which parts are valid), the torso's roll and pitch, the
measured ZMP (both soles' CoPs weighted by their forces), each foot's force and CoP in its sole
frame, the capture point and the estimated CoM. The ZMP, the capture point and the CoM are in the
level frame (the torso frame turned by roll and pitch: z up, x the torso's heading) relative to the
support foot's sole point (`est_flags` bit 3: 0 right, 1 left); the host places them in the plan's
frame at that foot's planned sole point (`marcha.device.log_zmp.measured_zmp`), the plan's CoM and
reference ZMP being in that frame. A field that is not valid is 0 and its flag bit clear.

Sizes (generated from protocol.toml, firmware/fw_config.h and the parameter files): LOG payload {log_payload} bytes, {log_wire} bytes on the wire (COBS,
header, CRC and delimiter included; {log_wire_v4} with protocol 5's {log_payload_v4}-byte payload). The
Teensy's transmit ring (`FW_TX_RING`, firmware/fw_config.h, {tx_ring} bytes) takes a record while
it has room for a whole frame of the largest size ({max_wire} bytes), so it holds {ring_records} LOG
records ({ring_records_v4} with protocol 5) before the device drops one and counts it. The stream,
one record per instant (`log_every` 1): {rate_default:.0f} records/s at the default gait ({n_default} instants per
{t_default:g} s step) are {bps_default:,.0f} B/s ({bps_default_v4:,.0f} with protocol 5); the fastest example,
host/examples/fast_walk.toml ({n_fast} instants per {t_fast:.2f} s), {rate_fast:.1f} records/s, {bps_fast:,.0f} B/s. The
Teensy's link is USB full speed (12 Mbit/s); over a UART of 57600 baud (5,760 B/s) the default
walk needs `log_every` {every_57600} (protocol 5 fitted with {every_57600_v4}).

## App parameter group

| index | name | unit | default | range | meaning |
|---|---|---|---|---|---|
{app_rows}

## Messages
"""


def log_link_figures(p: Protocol = PROTOCOL) -> dict:
    """LOG's size on the wire, the records the Teensy's transmit ring holds and the stream's rate at
    the default gait and at host/examples/fast_walk.toml (docs/protocol.md)."""
    import re
    from marcha.gait.paramfile import load_param_file
    from marcha.gait.params import default_params
    repo = PROTOCOL_FILE.resolve().parents[3]
    m = p.by_name["LOG"]
    names = [f.name for f in m.fields]
    # protocol 5: the fields up to the joint angles, without the state estimate of protocol 6
    v4 = m.fixed_size - sum(f.wire_size for f in m.fields[names.index("q_bam16") + 1:])

    def wire(payload: int) -> int:
        return len(encode_frame(m.id, 0, bytes(payload)))
    max_wire = HEADER_SIZE + p.max_payload + CRC_SIZE + 1 + 1
    ring = int(re.search(r"#define FW_TX_RING (\d+)u", (repo / "firmware" / "fw_config.h").read_text()).group(1))
    held = lambda w: (ring - max_wire) // w + 1
    g0 = default_params().gait
    g1 = load_param_file(repo / "host" / "examples" / "fast_walk.toml").params.gait
    r0, r1 = g0.samples_per_step / g0.T, g1.samples_per_step / g1.T
    return {"log_payload": m.fixed_size, "log_wire": wire(m.fixed_size), "log_payload_v4": v4, "log_wire_v4": wire(v4),
            "tx_ring": ring, "ring_records": held(wire(m.fixed_size)), "ring_records_v4": held(wire(v4)),
            "rate_default": r0, "n_default": g0.samples_per_step, "t_default": g0.T,
            "bps_default": r0 * wire(m.fixed_size), "bps_default_v4": r0 * wire(v4),
            "every_57600": -(-int(r0 * wire(m.fixed_size)) // 5760), "every_57600_v4": -(-int(r0 * wire(v4)) // 5760),
            "n_fast": g1.samples_per_step, "t_fast": g1.T, "rate_fast": r1, "bps_fast": r1 * wire(m.fixed_size)}


def gen_protocol_doc(proto: Protocol | None = None) -> str:
    p = proto or PROTOCOL
    raw = tomllib.loads(PROTOCOL_FILE.read_text(encoding="utf-8"))

    def comments(section: str) -> dict[str, str]:
        """the inline comments of a [section] of protocol.toml (meaning of each code)"""
        out, inside = {}, False
        for line in PROTOCOL_FILE.read_text(encoding="utf-8").splitlines():
            if line.startswith("["):
                inside = line.strip() == f"[{section}]"
                continue
            if inside and "=" in line:
                k, rest = line.split("=", 1)
                out[k.strip()] = rest.split("#", 1)[1].strip() if "#" in rest else ""
        return out

    def rows(section: str, values: dict[str, int], with_doc: bool) -> str:
        c = comments(section)
        if with_doc:
            return "\n".join(f"| {k} | {v} | {c.get(k, '')} |" for k, v in values.items())
        return "\n".join(f"| {k} | {v} |" for k, v in values.items())
    del raw
    text = _DOC_HEAD.format(**log_link_figures(p),note=HEADER_NOTE.replace("do not edit", "edit protocol.toml and run `make gen`"),
                            max_payload=p.max_payload, crc="CRC-16/CCITT-FALSE", version=p.version,
                            max_wire=HEADER_SIZE + p.max_payload + CRC_SIZE + 1 + 1,
                            groups=", ".join(f"{i} = {g}" for i, g in enumerate(p.param_groups)),
                            nack_rows=rows("nack", p.nack, True), state_rows=rows("state", p.state, False),
                            event_rows=rows("event", p.event, True),
                            cycles_rows=rows("cycles_source", p.cycles_source, True),
                            sensor_fault_rows=rows("sensor_fault", p.sensor_fault, True),
                            fall_rows=rows("fall_cause", p.fall_cause, True),
                            end_rows=rows("end_reason", p.end_reason, True),
                            app_rows="\n".join(f"| {i} | `{a['name']}` | {a['unit']} | {a['default']} | "
                                               f"{app_param_range(a)} | {a['doc']} |"
                                               for i, a in enumerate(p.app_params)))
    out = [text]
    for m in p.messages:
        out.append(f"### 0x{m.id:02X} {m.name} ({'host -> device' if m.dir == 'h2d' else 'device -> host'})\n")
        out.append(f"{m.doc}. Payload {m.fixed_size}" + (f"..{m.max_size}" if m.max_size != m.fixed_size else "")
                   + " bytes.\n")
        if m.fields:
            out.append("| field | type | range | meaning |\n|---|---|---|---|")
            for f in m.fields:
                rng = ""
                if f.min is not None or f.max is not None:
                    lo, hi = f.limits
                    rng = f"{lo}..{hi}"
                if f.is_array:
                    rng = f"`{f.count}` elements, at most {f.max_count}"
                elif f.fixed:
                    rng = f"{f.fixed} elements" + (f", each {rng}" if rng else "")
                out.append(f"| `{f.name}` | {f.type} | {rng} | {f.doc} |")
            out.append("")
    return "\n".join(out).rstrip("\n") + "\n"
