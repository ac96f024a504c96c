"""Host link codec (Python twin of lib/host_link) against the shared vectors and the protocol file."""
import struct
import time

import pytest
from cobs import cobs

from marcha.codegen import protocol_c, protocol_vectors
from marcha.device import link
from marcha.device import codec
from marcha.device.codec import FrameDecoder, ProtocolError, encode_frame, pack, unpack
from marcha.device.protocol import PROTOCOL, PROTOCOL_FILE, load_protocol


def test_crc_is_ccitt_false_check_value():
    assert codec.crc16(b"123456789") == 0x29B1


def test_frame_layout_by_hand():
    wire = encode_frame(0x08, 5, b"\x01")
    raw = cobs.decode(wire[:-1])
    assert wire[-1] == 0 and 0 not in wire[:-1]
    assert raw[:4] == bytes([0x08, 5, 1, 1])
    assert int.from_bytes(raw[4:], "big") == codec.crc16(bytes([0x08, 5, 1, 1]))


@pytest.mark.parametrize("name,seq,fields", protocol_vectors.vector_messages(), ids=lambda v: str(v) if isinstance(v, str) else None)
def test_good_vectors_round_trip(name, seq, fields):
    payload = pack(name, **fields)
    frames = list(FrameDecoder().feed(encode_frame(PROTOCOL.by_name[name].id, seq, payload)))
    assert len(frames) == 1 and isinstance(frames[0], codec.Frame)
    f = frames[0]
    assert (f.type, f.seq, f.payload) == (PROTOCOL.by_name[name].id, seq, payload)
    got_name, got = unpack(f.type, f.payload)
    assert got_name == name
    for k, v in fields.items():
        assert got[k] == v


@pytest.mark.parametrize("what,wire,frame_reason,msg_reason", protocol_vectors.vector_bad_frames(), ids=lambda v: v if isinstance(v, str) else None)
def test_bad_vectors_rejected_with_reason(what, wire, frame_reason, msg_reason):
    out = list(FrameDecoder().feed(wire))
    assert len(out) == 1
    if frame_reason:
        assert isinstance(out[0], ProtocolError) and out[0].reason == frame_reason, out[0]
    else:
        with pytest.raises(ProtocolError) as e:
            unpack(out[0].type, out[0].payload)
        assert e.value.reason == msg_reason


def test_range_error_names_field_value_and_range():
    with pytest.raises(ProtocolError) as e:
        unpack(PROTOCOL.by_name["TORQUE"].id, b"\x02")
    assert (e.value.reason, e.value.field, e.value.value, e.value.min, e.value.max) == (PROTOCOL.nack["RANGE"], 0, 2, 0, 1)
    assert "TORQUE.on = 2" in str(e.value) and "0..1" in str(e.value)


def test_pack_refuses_out_of_range_unless_asked():
    with pytest.raises(ProtocolError):
        pack("GET_PARAMS", group=3)
    assert pack("GET_PARAMS", check=False, group=3) == b"\x03"


def test_decoder_resyncs_after_noise_and_split_reads():
    good = encode_frame(0x09, 77, b"")
    stream = b"\x13\x37\xff\x00\x00\x42\x00" + good + good
    dec = FrameDecoder()
    out = []
    for i in range(0, len(stream), 3):        # arbitrary read boundaries
        out += list(dec.feed(stream[i:i + 3]))
    assert [type(o).__name__ for o in out] == ["ProtocolError", "ProtocolError", "Frame", "Frame"]
    assert out[2].seq == 77


def test_every_message_fits_and_ids_are_unique_and_directed():
    assert {m.dir for m in PROTOCOL.messages} == {"h2d", "d2h"}
    for m in PROTOCOL.messages:
        assert m.max_size <= PROTOCOL.max_payload
        assert (m.id & 0x80 != 0) == (m.dir == "d2h"), m.name


def test_log_record_has_every_field_the_issue_asks_for():
    names = [f.name for f in PROTOCOL.by_name["LOG"].fields]
    for want in ["time_us", "zmp_ref_x_um", "zmp_before_x_um", "zmp_after_x_um", "com_z_um", "fitness",
                 "generations", "cycles", "servo_errors", "index"]:
        assert want in names


def test_c_header_matches_protocol_constants():
    h = protocol_c.gen_c_header()
    assert f"#define HL_MAX_PAYLOAD {PROTOCOL.max_payload}u" in h
    for k, v in PROTOCOL.nack.items():
        assert f"#define HL_NACK_{k} {v}u" in h
    # struct sizes: the largest message fits the C payload buffer
    assert max(m.max_size for m in PROTOCOL.messages) == struct.calcsize("<BB32i")


class _Port:
    """A pyserial-like port whose read() fails once `broken` is set (a hung-up serial device)."""

    def __init__(self):
        self.broken = False
        self.in_waiting = 0

    def read(self, n):
        import time
        if self.broken:
            raise OSError("device reports readiness to read but returned no data")
        time.sleep(0.005)
        return b""

    def write(self, data):
        return len(data)

    def flush(self):
        pass


def test_client_alive_follows_the_reader_thread():
    import time
    p = _Port()
    c = link.Client(p, timeout=0.1)
    assert c.alive
    p.broken = True                         # the port fails under the reader
    for _ in range(100):
        if not c.alive:
            break
        time.sleep(0.01)
    assert not c.alive
    c2 = link.Client(_Port(), timeout=0.1)
    assert c2.alive
    c2.close()
    assert not c2.alive


def test_fixed_arrays_pack_unpack_and_range_check(tmp_path):
    """`type[N]` fields: always N elements on the wire, each checked against min/max."""
    text = PROTOCOL_FILE.read_text().replace(
        '{ name = "on", type = "u8", min = 0, max = 1 },',
        '{ name = "on", type = "u8", min = 0, max = 1 },\n  { name = "pair", type = "i16[2]", min = -5, max = 5 },')
    p = tmp_path / "proto.toml"
    p.write_text(text)
    proto = load_protocol(p)
    m = proto.by_name["TORQUE"]
    assert (m.fixed_size, m.max_size) == (5, 5)
    b = pack("TORQUE", proto=proto, on=1, pair=[-5, 4])
    assert b == bytes([1]) + struct.pack("<2h", -5, 4)
    assert unpack(m.id, b, proto) == ("TORQUE", {"on": 1, "pair": [-5, 4]})
    with pytest.raises(ProtocolError) as e:
        pack("TORQUE", proto=proto, on=1, pair=[6, 0])
    assert (e.value.reason, e.value.field, e.value.value, e.value.min, e.value.max) == (PROTOCOL.nack["RANGE"], 1, 6, -5, 5)
    with pytest.raises(ProtocolError) as e:
        unpack(m.id, bytes([1]) + struct.pack("<2h", 0, -6), proto)
    assert e.value.reason == PROTOCOL.nack["RANGE"] and e.value.value == -6
    with pytest.raises(ProtocolError) as e:
        pack("TORQUE", proto=proto, on=1, pair=[1])
    assert e.value.reason == PROTOCOL.nack["LENGTH"]


def test_fixed_arrays_generate_c_that_round_trips(tmp_path):
    """The C codec generated for a `type[N]` field with a range packs, unpacks and range-checks."""
    import shutil
    import subprocess
    from marcha.codegen.protocol_c import gen_c_header, gen_c_source
    text = PROTOCOL_FILE.read_text().replace(
        '{ name = "on", type = "u8", min = 0, max = 1 },',
        '{ name = "on", type = "u8", min = 0, max = 1 },\n  { name = "pair", type = "i16[2]", min = -5, max = 5 },')
    p = tmp_path / "proto.toml"
    p.write_text(text)
    proto = load_protocol(p)
    (tmp_path / "host_link_msgs.h").write_text(gen_c_header(proto))
    (tmp_path / "host_link_msgs.c").write_text(gen_c_source(proto))
    (tmp_path / "main.c").write_text("""#include "host_link_msgs.h"
int main(void)
{
    hl_msg_t m, back;
    hl_field_error_t e;
    uint8_t out[HL_MAX_PAYLOAD];
    m.torque.on = 1; m.torque.pair[0] = -5; m.torque.pair[1] = 4;
    int16_t n = hl_msg_pack(HL_MSG_TORQUE, &m, out);
    if (n != 5 || out[1] != 0xFB || out[2] != 0xFF || out[3] != 4) return 1;
    if (hl_msg_unpack(HL_MSG_TORQUE, out, 5, &back, &e) != 0 || back.torque.pair[0] != -5 || back.torque.pair[1] != 4) return 2;
    out[3] = 6;
    if (hl_msg_unpack(HL_MSG_TORQUE, out, 5, &back, &e) != HL_NACK_RANGE || e.field != 1 || e.value != 6) return 3;
    return 0;
}
""")
    cc = shutil.which("gcc") or shutil.which("cc")
    exe = tmp_path / "t"
    repo = PROTOCOL_FILE.parents[3]
    subprocess.run([cc, "-std=c11", "-Wall", "-Wextra", "-Werror", "-I", str(tmp_path),
                    "-I", str(repo / "lib/host_link/include"), "-o", str(exe),
                    str(tmp_path / "main.c"), str(tmp_path / "host_link_msgs.c")], check=True)
    assert subprocess.run([str(exe)]).returncode == 0


class _ScriptedPort:
    """A pyserial-like port: each written frame is answered with the frames `answer(type, seq)` gives."""

    def __init__(self, answer):
        import threading
        self.answer, self.buf, self.cv = answer, bytearray(), threading.Condition()
        self.dec = FrameDecoder()

    @property
    def in_waiting(self):
        return len(self.buf)

    def write(self, data):
        for f in self.dec.feed(data):
            with self.cv:
                self.buf += b"".join(self.answer(f.type, f.seq))
                self.cv.notify_all()

    def flush(self):
        pass

    def read(self, n):
        with self.cv:
            if not self.buf:
                self.cv.wait(0.02)
            out, self.buf[:] = bytes(self.buf[:n]), self.buf[n:]
            return out


def _frame(name, seq, **fields):
    return encode_frame(PROTOCOL.by_name[name].id, seq, pack(name, **fields))


def _status(seq, ticks):
    return _frame("STATUS", seq, time_us=0, state=0, torque=0, step=0, steps_planned=0, plans_late=0, ticks=ticks,
                  tick_late_max_us=0, fault_id=0, fault_code=0, store_status=0, rx_errors=0, log_seq=0,
                  log_dropped=0, legacy_lines=0, legacy_rejected=0)


def test_request_takes_only_the_reply_to_its_own_command():
    """Replies meant for someone else (another process's ESTOP ACK, a late reply of another seq, a
    reply of another kind, a NACK to an unreadable frame, which names type 0) are skipped."""
    def answer(t, seq):
        hello = dict(protocol_version=PROTOCOL.version, firmware_version=1, max_payload=192, n_gait=1, n_ga=1,
                     n_app=3, tick_hz=100, store_status=0)
        return [_frame("ACK", 0, ref_type=PROTOCOL.by_name["ESTOP"].id, ref_seq=seq),
                _frame("NACK", 1, ref_type=0, ref_seq=0, reason=PROTOCOL.nack["CRC"], field=255, value=0, min=0, max=0),
                _frame("HELLO_REPLY", seq, **hello),
                _status((seq + 1) & 0xFF, 7),
                _status(seq, 42)]
    c = link.Client(_ScriptedPort(answer), timeout=1.0)
    try:
        assert c.status()["ticks"] == 42
    finally:
        c.close()


def test_status_asks_again_when_its_reply_is_lost():
    calls = []

    def answer(t, seq):
        calls.append(seq)
        return [] if len(calls) == 1 else [_status(seq, 5)]    # the first reply went to another reader
    c = link.Client(_ScriptedPort(answer), timeout=0.3)
    try:
        assert c.status()["ticks"] == 5 and len(calls) == 2
    finally:
        c.close()


class _BytesPort:
    """A port that hands out the given bytes, then nothing."""

    def __init__(self, data: bytes):
        self.data = bytearray(data)

    @property
    def in_waiting(self):
        return len(self.data)

    def read(self, n):
        if not self.data:
            time.sleep(0.01)
            return b""
        out, self.data = bytes(self.data[:n]), self.data[n:]
        return out

    def write(self, b):
        return len(b)

    def flush(self):
        pass


def test_a_short_or_hostile_log_record_is_rejected_with_a_reason():
    """LOG of protocol 6 is 120 bytes: a protocol-5 record (81 bytes, no state estimate), a protocol-4
    one (61 bytes, no joint angles), one byte short or long, and a frame whose length field lies are
    each refused (LENGTH, the sizes named), never appended to the records; the good record around
    them is, with its ten angles."""
    m = PROTOCOL.by_name["LOG"]
    n = 120
    assert m.fixed_size == m.max_size == n
    good = dict(protocol_vectors.vector_messages()[[v[0] for v in protocol_vectors.vector_messages()].index("LOG")][2])
    payload = pack("LOG", **good)
    for size in (61, 81, n - 1, n + 1):
        with pytest.raises(ProtocolError) as e:
            unpack(m.id, payload[:size] if size < n else payload + b"\x00")
        assert e.value.reason == PROTOCOL.nack["LENGTH"] and (e.value.value, e.value.min, e.value.max) == (size, n, n)
        assert f"LOG: payload of {size} bytes, expected {n}..{n}" in str(e.value)
    lying = bytearray(cobs.decode(encode_frame(m.id, 3, payload)[:-1])[:-2])
    lying[2] = 60                                              # the length field says 60
    lying += codec.crc16(bytes(lying)).to_bytes(2, "big")
    stream = (encode_frame(m.id, 1, payload[:61]) + cobs.encode(bytes(lying)) + b"\x00"
              + encode_frame(m.id, 2, payload) + encode_frame(m.id, 4, payload + b"\x01"))
    c = link.Client(_BytesPort(stream))
    deadline = time.monotonic() + 2.0
    while len(c.rx_errors) < 3 and time.monotonic() < deadline:
        time.sleep(0.01)
    c.close()
    assert [e.reason for e in c.rx_errors] == [PROTOCOL.nack["LENGTH"]] * 3
    assert len(c.logs) == 1 and c.logs[0]["q_bam16"] == good["q_bam16"] and c.logs[0]["index"] == good["index"]


def test_a_walk_log_with_a_bad_angle_column_is_refused(tmp_path):
    """The CSV side: an angle beyond signed bam16, or a log with some of the ten angle columns, is
    refused naming the line, the column and the range."""
    from marcha.device import logs
    names = logs.log_fields()
    row = {k: 0 for k in names}
    p = tmp_path / "w.csv"
    p.write_text("# marcha walk log\n" + ",".join(names) + "\n" + ",".join(str(row[k]) for k in names) + "\n"
                 + ",".join("40000" if k == "q_bam16_3" else "1" for k in names) + "\n")
    with pytest.raises(logs.LogError, match=r"w.csv:4: q_bam16_3 = 40000 is outside -32768..32767"):
        logs.read_log(p)
    keep = [k for k in names if k != "q_bam16_9"]
    p.write_text(",".join(keep) + "\n" + ",".join("0" for _ in keep) + "\n")
    with pytest.raises(logs.LogError, match=r"9 of the 10 joint-angle columns"):
        logs.read_log(p)
