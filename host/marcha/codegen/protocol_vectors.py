"""The host-link test vectors from data/protocol.toml: one frame of every message with chosen
values and frames the decoders must refuse, as C tables (test/vectors/host_link_vectors.h) the C
and Python suites both read."""
from __future__ import annotations

from cobs import cobs

from marcha.device.codec import FrameDecoder, crc16, encode_frame, pack
from marcha.device.protocol import Message, PROTOCOL
from marcha.codegen.protocol_c import HEADER_NOTE, c_name


# ------------------------------------------------------------------ shared test vectors
def vector_messages() -> list[tuple[str, int, dict]]:
    """One or more sample messages per type (name, seq, fields): edge values, zeros, negative numbers."""
    out = [("HELLO", 0, {"protocol_version": PROTOCOL.version}),
           ("GET_PARAMS", 1, {"group": 2}),
           ("SET_PARAMS", 2, {"group": 0, "values": [60000, -1, 0, 2**31 - 1, -2**31, 256, 0x00FF00FF]}),
           ("SET_PARAMS", 255, {"group": 1, "values": [(-1) ** i * (i * 1_000_003) for i in range(32)]}),
           ("SET_PARAMS", 3, {"group": 2, "values": []}),
           ("STAGE_PARAMS", 20, {"group": 1, "values": [60000, -1, -2**31, 2**31 - 1]}),
           ("TORQUE", 4, {"on": 1})]
    for i, n in enumerate(["PLAN", "START", "STOP", "ESTOP", "GET_STATUS", "CLEAR", "LEGACY", "GET_SERVOS",
                              "SAVE_PARAMS", "COMMIT_PARAMS", "KEEPALIVE", "GET_SENSORS"]):
        out.append((n, 10 + i, {}))
    out += [("HELLO_REPLY", 0, {"protocol_version": 1, "firmware_version": 0x000100, "max_payload": 192,
                                "n_gait": 14, "n_ga": 12, "n_app": 3, "tick_hz": 100, "store_status": 2,
                                "cycles_hz": 1_000_000_000, "cycles_source": 2, "store_seq": 0xFFFFFFFE}),
            ("ACK", 7, {"ref_type": 3, "ref_seq": 200}),
            ("NACK", 8, {"ref_type": 3, "ref_seq": 9, "reason": 9, "field": 2, "value": -5, "min": 0, "max": 40000}),
            ("PARAMS", 9, {"group": 2, "values": [1000, 500, 1]}),
            ("STATUS", 10, {"time_us": 123456789, "state": 3, "torque": 1, "step": 2, "steps_planned": 3,
                            "plans_late": 0, "ticks": 4000, "tick_late_max_us": 17, "fault_id": 0, "fault_code": 0,
                            "store_status": 0, "rx_errors": 5, "log_seq": 100, "log_dropped": 1,
                            "legacy_lines": 300, "legacy_rejected": 2, "sensors": 3, "imu_fault": 6,
                            "imu_calibrated": 1, "sole_faults": 0x0404, "est_flags": 0xA7, "end_reason": 3, "alarm_id": 13,
                            "alarm_error": 0x24}),
            ("LOG", 11, {"index": 41, "time_us": 2_020_000, "step": 1, "instant": 17, "flags": 1,
                         "zmp_ref_x_um": 30000, "zmp_ref_y_um": -35360, "zmp_before_x_um": 41234,
                         "zmp_before_y_um": -20000, "zmp_after_x_um": 30555, "zmp_after_y_um": -34000,
                         "com_x_um": 29000, "com_y_um": -12000, "com_z_um": 171000, "fitness": 1234,
                         "generations": 12, "cycles": 5_000_000, "servo_errors": 0,
                         "q_bam16": [-32768, 32767, 0, -1, 1, 4551, -9102, 18204, -27307, 27307],
                         "est_flags": 0xEF, "roll_bam16": -182, "pitch_bam16": 32767, "zmp_meas_x_um": -12345,
                         "zmp_meas_y_um": 2_000_000_000, "foot_force_mn": [65535, 0], "foot_cop_10um": [-5000, 3000, -32768, 32767],
                         "cp_x_um": -2_147_483_648, "cp_y_um": 34000, "com_meas_10um": [-377, 3536, 16500]}),
            ("EVENT", 12, {"code": 5, "detail": 13, "value": -2, "time_us": 0xFFFFFFFF}),
            ("SENSORS", 15, {"sensors": 3, "imu_status": 7, "imu_fault": 0, "imu_calibrated": 1, "cal_refusals": 65535,
                             "imu_raw": [-32768, 32767, 8192, -1500, 300, -300, 0],
                             "gyro_bias_q7": [38400, -2147483648, 2147483647],
                             "counts": [0, 4095, 1453, 406, 1, 2, 3, 65535], "cell_mn": [0, 50000, 1000, 200, 0, 0, 0, 65535],
                             "sole_faults": 0x07FF, "est_flags": 0, "roll_bam16": -32768, "pitch_bam16": 1}),
            ("SERVOS", 13, {"id": list(range(9, 19)), "position": [0, 1023, 512, 300, 700, 512, 1, 1022, 65535, 256],
                            "goal": [65535, 0, 512, 301, 699, 512, 2, 1021, 100, 257],
                            "voltage_dv": [120, 0, 255, 119, 121, 120, 120, 90, 140, 120],
                            "temperature_c": [40, 90, 0, 255, 41, 40, 40, 40, 39, 85],
                            "error": [0, 0x04, 0x20, 0x7F, 0, 0, 0x01, 0, 0, 0x80],
                            "result": [0, 13, 12, 1, 0, 0, 18, 0, 2, 0]}),
            # the commanded walk: a command at its fields' edges, a footstep at its types' edges
            ("WALK", 16, {"forward_mm": -60, "lateral_mm": 10, "turn_cdeg": -4000, "stop": 1}),
            ("WALK", 17, {"forward_mm": 50, "lateral_mm": -10, "turn_cdeg": 4000, "stop": 0}),
            ("STEP", 18, {"step": 0xFFFFFFFF, "x_um": -2**31, "y_um": 2**31 - 1, "turn_cdeg": -32768,
                          "forward_mm": 32767, "lateral_mm": -1, "flags": 3})]
    return out


def vector_bad_frames() -> list[tuple[str, bytes, int, int]]:
    """(what, wire bytes, expected decoder reason (0 = frame decodes), expected unpack reason)."""
    n = PROTOCOL.nack
    log = PROTOCOL.by_name["LOG"]
    good = encode_frame(PROTOCOL.by_name["TORQUE"].id, 5, pack("TORQUE", on=1))
    raw = bytearray(cobs.decode(good[:-1]))
    flipped = bytearray(raw)
    flipped[3] ^= 0x01                                   # payload bit flip: CRC fails
    bad_len = bytearray(raw[:-2])
    bad_len[2] = 2                                       # length field says 2, payload is 1
    bad_len += crc16(bytes(bad_len)).to_bytes(2, "big")

    walk = PROTOCOL.by_name["WALK"]
    order = "little" if pack("WALK", forward_mm=1, lateral_mm=0, turn_cdeg=0, stop=0)[0] == 1 else "big"

    def walk_payload(fwd: int, lat: int, turn: int, stop: int) -> bytes:   # the fields unchecked
        return b"".join(v.to_bytes(2, order, signed=True) for v in (fwd, lat, turn)) + bytes([stop])

    def frame_of(raw_body: bytes) -> bytes:
        return cobs.encode(raw_body + crc16(raw_body).to_bytes(2, "big")) + b"\x00"

    return [
        ("crc", cobs.encode(bytes(flipped)) + b"\x00", n["CRC"], 0),
        ("crc_in_checksum", cobs.encode(bytes(raw[:-1]) + bytes([raw[-1] ^ 0x80])) + b"\x00", n["CRC"], 0),
        ("short", cobs.encode(b"\x08\x05") + b"\x00", n["LENGTH"], 0),
        ("length_field", cobs.encode(bytes(bad_len)) + b"\x00", n["LENGTH"], 0),
        ("overlong", bytes([0x01]) * (FrameDecoder.MAX_ENCODED + 10) + b"\x00", n["LENGTH"], 0),
        ("cobs_code_past_end", bytes([0x09, 0x08, 0x05]) + b"\x00", n["FRAMING"], 0),
        ("unknown_type", frame_of(bytes([0x55, 1, 0])), 0, n["UNKNOWN_TYPE"]),
        ("torque_range", frame_of(bytes([0x08, 2, 1, 2])), 0, n["RANGE"]),
        ("group_range", frame_of(bytes([0x02, 3, 1, 7])), 0, n["RANGE"]),
        ("hello_payload_size", frame_of(bytes([0x01, 4, 3, 1, 0, 0])), 0, n["LENGTH"]),
        ("set_params_count_mismatch", frame_of(bytes([0x03, 5, 6, 0, 2, 1, 0, 0, 0])), 0, n["LENGTH"]),
        ("set_params_count_range", frame_of(bytes([0x03, 6, 2, 0, 33])), 0, n["RANGE"]),
        # a LOG record of protocol 4 (61 bytes, no joint angles) and one a byte too long
        ("log_short", frame_of(bytes([log.id, 7, log.fixed_size - 20]) + bytes(log.fixed_size - 20)), 0, n["LENGTH"]),
        ("log_long", frame_of(bytes([log.id, 8, log.fixed_size + 1]) + bytes(log.fixed_size + 1)), 0, n["LENGTH"]),
        # WALK: each field one past its range, the stop flag 2, a payload a byte short
        ("walk_forward_range", frame_of(bytes([walk.id, 9, walk.fixed_size]) + walk_payload(51, 0, 0, 0)), 0, n["RANGE"]),
        ("walk_lateral_range", frame_of(bytes([walk.id, 10, walk.fixed_size]) + walk_payload(0, -11, 0, 0)), 0, n["RANGE"]),
        ("walk_turn_range", frame_of(bytes([walk.id, 11, walk.fixed_size]) + walk_payload(0, 0, 4001, 0)), 0, n["RANGE"]),
        ("walk_stop_range", frame_of(bytes([walk.id, 12, walk.fixed_size]) + walk_payload(0, 0, 0, 2)), 0, n["RANGE"]),
        ("walk_short", frame_of(bytes([walk.id, 13, walk.fixed_size - 1]) + walk_payload(0, 0, 0, 0)[:-1]), 0, n["LENGTH"]),
    ]


def _c_bytes(b: bytes) -> str:
    return "{ " + ", ".join(f"0x{x:02X}" for x in b) + " }" if b else "{ 0 }"


def _c_struct(m: Message, fields: dict) -> str:
    parts = []
    for f in m.fields:
        if f.is_array or f.fixed:
            vals = fields.get(f.name, [0] * f.fixed)
            parts.append(f".{f.name} = {{ " + (", ".join(_c_int(v, f.base) for v in vals) or "0") + " }")
        elif f.name == (next((a.count for a in m.fields if a.is_array), None)) and f.name not in fields:
            parts.append(f".{f.name} = {len(fields.get(next(a.name for a in m.fields if a.is_array), []))}")
        else:
            parts.append(f".{f.name} = {_c_int(fields.get(f.name, 0), f.base)}")
    return "{ " + (", ".join(parts) if parts else ".unused_ = 0") + " }"


def _c_int(v: int, base: str) -> str:
    if base == "i32" and v == -2**31:
        return "INT32_MIN"
    return f"{v}u" if base.startswith("u") else str(v)


def gen_vectors() -> str:
    L = [f"/* {HEADER_NOTE} */",
         "/* Host link vectors from host/marcha/device/codec.py: the C codec must produce and accept these bytes. */",
         "#ifndef HOST_LINK_VECTORS_H", "#define HOST_LINK_VECTORS_H", "", "#include <stdint.h>",
         '#include "host_link_msgs.h"', "",
         "typedef struct {", "    const char *name;", "    uint8_t type, seq;", "    uint16_t payload_len;",
         "    uint8_t payload[HL_MAX_PAYLOAD];", "    uint16_t wire_len;", "    uint8_t wire[HL_MAX_PAYLOAD + 8];",
         "    hl_msg_t msg;", "} hl_good_vector_t;", "",
         "typedef struct {", "    const char *name;", "    uint16_t wire_len;", "    uint8_t wire[260];",
         "    uint8_t frame_reason; /* decoder result: 0 = a frame decodes */",
         "    uint8_t msg_reason;   /* then hl_msg_unpack's result */", "} hl_bad_vector_t;", "",
         "static const hl_good_vector_t HL_GOOD_VECTORS[] = {"]
    for name, seq, fields in vector_messages():
        m = PROTOCOL.by_name[name]
        payload = pack(name, **fields)
        wire = encode_frame(m.id, seq, payload)
        L.append(f'    {{ "{name}", 0x{m.id:02X}u, {seq}u, {len(payload)}u, {_c_bytes(payload)},')
        L.append(f"      {len(wire)}u, {_c_bytes(wire)},")
        L.append(f"      {{ .{c_name(m)} = {_c_struct(m, fields)} }} }},")
    L.append("};")
    L.append("#define HL_GOOD_VECTOR_COUNT (sizeof HL_GOOD_VECTORS / sizeof HL_GOOD_VECTORS[0])")
    L.append("")
    L.append("static const hl_bad_vector_t HL_BAD_VECTORS[] = {")
    for what, wire, fr, mr in vector_bad_frames():
        L.append(f'    {{ "{what}", {len(wire)}u, {_c_bytes(wire)}, {fr}u, {mr}u }},')
    L.append("};")
    L.append("#define HL_BAD_VECTOR_COUNT (sizeof HL_BAD_VECTORS / sizeof HL_BAD_VECTORS[0])")
    L.append("")
    L.append("#endif /* HOST_LINK_VECTORS_H */")
    L.append("")
    return "\n".join(L)
