"""The host link's client: talks to the firmware (or the SITL) over a serial port with the frames
of marcha.device.codec (retries, keep-alive), and the errors a device's replies raise.
"""
from __future__ import annotations

import queue
import threading
import time

from marcha.device.codec import FrameDecoder, ProtocolError, encode_frame, pack, unpack
from marcha.device.protocol import PROTOCOL


class LinkError(Exception):
    pass


class Nack(LinkError):
    def __init__(self, fields: dict, names: list[str] | None = None):
        self.fields = fields
        reason = PROTOCOL.reason_name(fields["reason"])
        what = f"{PROTOCOL.by_id.get(fields['ref_type'], None) and PROTOCOL.by_id[fields['ref_type']].name} rejected: {reason}"
        if fields["reason"] in (PROTOCOL.nack["RANGE"], PROTOCOL.nack["PARAM"]):
            fname = (names[fields["field"]] if names and fields["field"] < len(names) else f"#{fields['field']}")
            what += f": {fname} = {fields['value']} outside {fields['min']}..{fields['max']}"
        elif fields["reason"] == PROTOCOL.nack["STATE"]:
            what += f" (state {PROTOCOL.state_name(fields['value'])})"
        elif fields["reason"] == PROTOCOL.nack.get("TORQUE_OFF"):
            what += " (the servos' torque is off: run `marcha torque on` first)"
        elif fields["reason"] == PROTOCOL.nack["VERSION"]:
            what += f" (device speaks version {fields['value']})"
        elif fields["reason"] == PROTOCOL.nack.get("ALARM"):
            what += f" ({alarm_text(fields['field'], fields['value'])})"
        super().__init__(what)
        self.reason = fields["reason"]


def error_bit_names(bits: int) -> list[str]:
    """The names of a Dynamixel status error byte's set bits (protocol.toml servo_error_bits)."""
    return [n for b, n in enumerate(PROTOCOL.servo_error_bits) if bits >> b & 1]


def alarm_text(servo_id: int, bits: int) -> str:
    """A latched servo alarm in words: 'servo 13 alarm latched: overload (error bits 0x20)'."""
    names = ", ".join(error_bit_names(bits)) or "no error bit"
    return f"servo {servo_id} alarm latched: {names} (error bits 0x{bits & 0xFF:02X})"


def servo_entry(fields: dict, j: int) -> dict:
    """Entry j of a SERVOS message, with the error bits and the result code named (protocol.toml)."""
    e = {k: fields[k][j] for k in ("id", "position", "goal", "voltage_dv", "temperature_c", "error", "result")}
    if e["goal"] == 0xFFFF:
        e["goal"] = None
    e["errors"] = [n for b, n in enumerate(PROTOCOL.servo_error_bits) if e["error"] >> b & 1]
    r = e["result"]
    e["result_name"] = PROTOCOL.servo_results[r] if r < len(PROTOCOL.servo_results) else f"result {r}"
    return e


# consecutive empty wake-ups (10 ms apart) after which the reader takes the port as gone: 0.5 s
READER_EMPTY_WAKES = 50
RETRY_S = 0.25            # a request's reply not here after this: the same frame (same seq) is sent again
KEEPALIVE_S = 0.2         # the keep-alive timer (start_keepalive): well inside the default 1000 ms link timeout
NO_RETRY = {"LEGACY"}     # once the device switched to legacy lines, a repeated frame would be a line


class Client:
    """Talks to the firmware (or the SITL) over a pyserial-like port object.

    A reader thread decodes frames: replies (ACK/NACK/HELLO_REPLY/PARAMS/STATUS) go to `request`,
    LOG records and EVENTs are appended to `logs` / `events` in arrival order.

    Reliability (docs/protocol.md): a request whose reply has not come within `retry_s` is sent
    again with the same seq until `timeout` (the device answers a repeated command again without
    doing it twice; `retries` counts them); `start_keepalive()` starts a timer thread that sends
    KEEPALIVE whenever nothing was sent for its period, independent of the replies, so a lost
    reply never lets the firmware's link supervision expire.
    """

    REPLIES = {"ACK", "NACK", "HELLO_REPLY", "PARAMS", "STATUS", "SERVOS"}
    # the reply each request expects (others: ACK); a reply carries the request's seq
    ANSWERS = {"HELLO": "HELLO_REPLY", "GET_PARAMS": "PARAMS", "GET_STATUS": "STATUS", "GET_SERVOS": "SERVOS",
               "GET_SENSORS": "SENSORS"}

    def __init__(self, port, timeout: float = 2.0, retry_s: float = RETRY_S):
        self.port = port
        self.timeout = timeout
        self.retry_s = retry_s
        self.retries = 0                  # frames sent again for a reply that did not come
        self.keepalives = 0               # KEEPALIVE frames sent by the timer
        self.keepalive_s: float | None = None
        self._last_tx = 0.0
        self._ka_thread: threading.Thread | None = None
        self._ka_stop = threading.Event()
        self.seq = 0
        self.logs: list[dict] = []
        self.events: list[dict] = []
        self.steps: list[dict] = []     # STEP: a commanded walk's footsteps as the device made them final
        self.rx_errors: list[ProtocolError] = []
        self.replies: queue.Queue = queue.Queue()
        self._stop = threading.Event()
        self._boundary = threading.Event()   # close(at_frame_boundary): stop at the next delimiter
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._reader, daemon=True)
        self._thread.start()

    def close(self, at_frame_boundary: bool = False):
        """Stop the reader (and the keep-alive). at_frame_boundary: the reader first reads on to the
        end of a frame it is half way through, so a host that takes over the port next (a
        reconnect) starts at a whole frame: no record is cut in two."""
        self.stop_keepalive()
        if at_frame_boundary and self._thread.is_alive():
            self._boundary.set()
            self._thread.join(timeout=1.0)
        self._stop.set()
        self._thread.join(timeout=1.0)

    def start_keepalive(self, period_s: float = KEEPALIVE_S) -> None:
        """Send KEEPALIVE whenever nothing was sent for period_s (after a HELLO: before one the
        device refuses it), on a thread of its own: whatever the replies do, the firmware hears
        this host at least every period_s. A period of a fifth of link_timeout_ms or less keeps
        four in a row lost or late without a link loss."""
        self.keepalive_s = max(0.005, float(period_s))
        if self._ka_thread is not None and self._ka_thread.is_alive():
            return
        self._ka_stop.clear()
        self._ka_thread = threading.Thread(target=self._keepalive, daemon=True)
        self._ka_thread.start()

    def stop_keepalive(self) -> None:
        self._ka_stop.set()
        if self._ka_thread is not None:
            self._ka_thread.join(timeout=1.0)
            self._ka_thread = None

    def _keepalive(self):
        ka = PROTOCOL.by_name["KEEPALIVE"].id
        while not self._ka_stop.is_set() and not self._stop.is_set():
            period = self.keepalive_s or KEEPALIVE_S
            idle = time.monotonic() - self._last_tx
            if idle >= period:
                try:
                    with self._lock:
                        seq = self._next_seq()
                    self.send_raw(encode_frame(ka, seq))
                    self.keepalives += 1
                except Exception:          # the port is gone: the reader thread says so
                    return
                idle = 0.0
            self._ka_stop.wait(max(0.002, min(period - idle, period / 4)))

    @property
    def alive(self) -> bool:
        """True while the reader thread runs: False after close() or once the port failed (closed
        or hung up under us); then no reply, LOG or EVENT can arrive any more."""
        return self._thread.is_alive()

    def _reader(self):
        dec = FrameDecoder()
        empty_wakes = 0
        while not self._stop.is_set():
            if self._boundary.is_set() and not dec.buf:
                return                            # between two frames: the next reader starts clean
            try:
                data = self.port.read(1 if self._boundary.is_set() else (self.port.in_waiting or 1))
                empty_wakes = 0
            except Exception as e:   # port closed under us, or another reader took the bytes
                # pyserial's "readiness to read but returned no data": on a pty another process
                # reading the same port (`marcha estop` during a walk) took them; a port that is
                # really gone keeps saying so, and after READER_EMPTY_WAKES in a row it is closed
                if "returned no data" in str(e) and empty_wakes < READER_EMPTY_WAKES:
                    empty_wakes += 1
                    time.sleep(0.01)
                    continue
                return
            for item in dec.feed(data):
                if isinstance(item, ProtocolError):
                    self.rx_errors.append(item)
                    continue
                try:
                    name, fields = unpack(item.type, item.payload)
                except ProtocolError as e:
                    self.rx_errors.append(e)
                    continue
                if name == "LOG":
                    self.logs.append(fields)
                elif name == "EVENT":
                    self.events.append(fields)
                elif name == "STEP":
                    self.steps.append(fields)
                else:
                    self.replies.put((name, item.seq, fields))

    def send_raw(self, data: bytes):
        with self._lock:
            self.port.write(data)
            self.port.flush()
            self._last_tx = time.monotonic()

    def _next_seq(self) -> int:
        seq = self.seq
        self.seq = (self.seq + 1) & 0xFF
        return seq

    def send(self, name: str, check: bool = True, **values) -> int:
        frame_payload = pack(name, check=check, **values)
        with self._lock:
            seq = self._next_seq()
        self.send_raw(encode_frame(PROTOCOL.by_name[name].id, seq, frame_payload))
        return seq

    def wait_reply(self, timeout: float | None = None) -> tuple[str, dict]:
        try:
            name, _seq, fields = self.replies.get(timeout=self.timeout if timeout is None else timeout)
        except queue.Empty:
            raise LinkError("no reply from the device") from None
        return name, fields

    def request(self, name: str, check: bool = True, names: list[str] | None = None, **values) -> tuple[str, dict]:
        """Send one command and return its reply; a NACK raises `Nack`. Only the reply to this command
        counts: an ACK/NACK naming another type or seq, or a reply of another kind or seq (a late
        reply, one meant for another process on the same port, a NACK to an unreadable frame, which
        names type 0) is skipped. No reply within retry_s: the same frame (same seq) again, until
        `timeout` (the device answers a repeated command without doing it twice)."""
        type_id = PROTOCOL.by_name[name].id
        expect = self.ANSWERS.get(name, "ACK")
        payload = pack(name, check=check, **values)
        with self._lock:
            seq = self._next_seq()
        frame = encode_frame(type_id, seq, payload)
        self.send_raw(frame)
        now = time.monotonic()
        deadline = now + self.timeout
        resend_at = now + self.retry_s if self.retry_s and name not in NO_RETRY else float("inf")
        while True:
            try:
                rname, rseq, fields = self.replies.get(timeout=max(0.0, min(deadline, resend_at) - time.monotonic()))
            except queue.Empty:
                now = time.monotonic()
                if now >= deadline or not self.alive:
                    raise LinkError("no reply from the device") from None
                if now >= resend_at:
                    self.send_raw(frame)           # the reply (or the frame) was lost: ask again
                    self.retries += 1
                    resend_at = now + self.retry_s
                continue
            if rname in ("ACK", "NACK"):
                if fields["ref_seq"] != seq or fields["ref_type"] != type_id:
                    continue
                if rname == "NACK":
                    raise Nack(fields, names)
            elif rseq != seq:
                continue
            if rname != expect:
                continue
            return rname, fields

    # convenience wrappers used by the CLI
    def hello(self) -> dict:
        return self.request("HELLO", protocol_version=PROTOCOL.version)[1]

    def status(self, retries: int = 3) -> dict:
        """GET_STATUS; a lost reply is asked for again (GET_STATUS changes nothing), `retries` times:
        a second process on the same port (`marcha estop`) may have read it."""
        for attempt in range(retries + 1):
            try:
                return self.request("GET_STATUS")[1]
            except LinkError:
                if attempt == retries or not self.alive:
                    raise
        raise AssertionError("unreachable")

    def servos(self) -> list[dict]:
        """GET_SERVOS as one dict per joint (right q1..q5, left q1..q5): id, position, goal (None: none
        written), voltage_dv, temperature_c, error, result, errors (names of the set error bits), result_name."""
        f = self.request("GET_SERVOS")[1]
        return [servo_entry(f, j) for j in range(len(f["id"]))]

    def get_params(self, group: int) -> list[int]:
        return self.request("GET_PARAMS", group=group)[1]["values"]

    def set_params(self, group: int, values: list[int], names: list[str] | None = None) -> None:
        self.request("SET_PARAMS", names=names, group=group, count=len(values), values=list(values))

    def command(self, name: str, **values) -> None:
        self.request(name, **values)

    def wait_for(self, pred, timeout: float = 10.0, poll: float = 0.05, keepalive: bool = True) -> dict:
        """Poll STATUS until pred(status) holds (the polling keeps the link alive)."""
        deadline = time.monotonic() + timeout
        while True:
            st = self.status() if keepalive else None
            if st is not None and pred(st):
                return st
            if time.monotonic() > deadline:
                raise LinkError(f"timed out waiting; last status {st}")
            time.sleep(poll)
