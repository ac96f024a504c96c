"""The host link's codec, the Python twin of lib/host_link: message payloads (pack, unpack) and
frames (encode_frame, FrameDecoder), with the C side's checks and bounds, on the protocol of
marcha.device.protocol.

Frame on the wire (docs/protocol.md)::

    COBS( type u8 | seq u8 | len u8 | payload[len] | crc16 big-endian ) 0x00

CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) over type..payload, computed with the standard
library's ``binascii.crc_hqx(data, 0xFFFF)``; COBS from the ``cobs`` package.
"""
from __future__ import annotations

import binascii
import struct
from dataclasses import dataclass
from typing import Any, Iterator

from cobs import cobs

from marcha.device.protocol import PROTOCOL, Protocol

HEADER_SIZE = 3          # type, seq, len
CRC_SIZE = 2


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (check value of b'123456789' is 0x29B1)."""
    return binascii.crc_hqx(data, 0xFFFF)


class ProtocolError(Exception):
    """A frame or message the protocol rejects; `reason` is a NACK code of protocol.toml."""

    def __init__(self, reason: int, text: str, field: int = 255, value: int = 0, lo: int = 0, hi: int = 0):
        super().__init__(text)
        self.reason, self.field, self.value, self.min, self.max = reason, field, value, lo, hi


# ------------------------------------------------------------------ messages
def pack(name: str, check: bool = True, proto: Protocol = PROTOCOL, **values: Any) -> bytes:
    """Payload bytes of message `name`. `check=False` lets tests build out-of-range payloads."""
    m = proto.by_name[name]
    out = bytearray()
    arrays = {f.count: f for f in m.fields if f.is_array}
    for i, f in enumerate(m.fields):
        if f.is_array:
            seq = list(values.get(f.name, []))
            out += struct.pack(f"<{len(seq)}{f.fmt}", *seq)
            continue
        if f.fixed:
            seq = [int(v) for v in values.get(f.name, [0] * f.fixed)]
            if len(seq) != f.fixed:
                raise ProtocolError(proto.nack["LENGTH"], f"{name}.{f.name}: {len(seq)} elements, needs {f.fixed}",
                                    i, len(seq), f.fixed, f.fixed)
            lo, hi = f.limits
            for v in seq:
                if check and not lo <= v <= hi:
                    raise ProtocolError(proto.nack["RANGE"], f"{name}.{f.name} = {v} is outside {lo}..{hi}", i, v, lo, hi)
            out += struct.pack(f"<{f.fixed}{f.fmt}", *seq)
            continue
        if f.name in arrays and f.name not in values:
            v = len(values.get(arrays[f.name].name, []))
        else:
            v = int(values.get(f.name, 0))
        if check:
            lo, hi = f.limits
            if not lo <= v <= hi:
                raise ProtocolError(proto.nack["RANGE"], f"{name}.{f.name} = {v} is outside {lo}..{hi}", i, v, lo, hi)
        out += struct.pack("<" + f.fmt, v)
    return bytes(out)


def unpack(type_id: int, payload: bytes, proto: Protocol = PROTOCOL) -> tuple[str, dict]:
    """(name, fields) of a payload, with the same checks, in the same order, as the C unpacker."""
    m = proto.by_id.get(type_id)
    if m is None:
        raise ProtocolError(proto.nack["UNKNOWN_TYPE"], f"unknown message type 0x{type_id:02X}", value=type_id)
    if not m.fixed_size <= len(payload) <= m.max_size:
        raise ProtocolError(proto.nack["LENGTH"], f"{m.name}: payload of {len(payload)} bytes, expected "
                            f"{m.fixed_size}..{m.max_size}", value=len(payload), lo=m.fixed_size, hi=m.max_size)
    out: dict[str, Any] = {}
    pos = 0
    for i, f in enumerate(m.fields):
        if f.is_array:
            n = out[f.count]
            need = pos + n * f.size
            if len(payload) != need:
                raise ProtocolError(proto.nack["LENGTH"], f"{m.name}: {n} x {f.name} need {need} bytes, got "
                                    f"{len(payload)}", value=len(payload), lo=need, hi=need)
            out[f.name] = list(struct.unpack_from(f"<{n}{f.fmt}", payload, pos))
            pos = need
            continue
        if f.fixed:
            seq = list(struct.unpack_from(f"<{f.fixed}{f.fmt}", payload, pos))
            pos += f.wire_size
            lo, hi = f.limits
            for v in seq:
                if not lo <= v <= hi:
                    raise ProtocolError(proto.nack["RANGE"], f"{m.name}.{f.name} = {v} is outside {lo}..{hi}", i, v, lo, hi)
            out[f.name] = seq
            continue
        (v,) = struct.unpack_from("<" + f.fmt, payload, pos)
        pos += f.size
        lo, hi = f.limits
        if not lo <= v <= hi:
            raise ProtocolError(proto.nack["RANGE"], f"{m.name}.{f.name} = {v} is outside {lo}..{hi}", i, v, lo, hi)
        out[f.name] = v
    if pos != len(payload):
        raise ProtocolError(proto.nack["LENGTH"], f"{m.name}: payload of {len(payload)} bytes, expected {pos}",
                            value=len(payload), lo=pos, hi=pos)
    return m.name, out


# ------------------------------------------------------------------ frames
def encode_frame(type_id: int, seq: int, payload: bytes = b"") -> bytes:
    if len(payload) > PROTOCOL.max_payload:
        raise ValueError(f"payload of {len(payload)} bytes > max {PROTOCOL.max_payload}")
    body = bytes([type_id, seq & 0xFF, len(payload)]) + payload
    return cobs.encode(body + crc16(body).to_bytes(2, "big")) + b"\x00"


@dataclass
class Frame:
    type: int
    seq: int
    payload: bytes


class FrameDecoder:
    """Streaming decoder with the C decoder's bounds and results.

    `feed(data)` yields Frame objects and ProtocolError objects (CRC, LENGTH, FRAMING) in order.
    """

    MAX_ENCODED = HEADER_SIZE + PROTOCOL.max_payload + CRC_SIZE + 2   # COBS adds 1 byte per 254

    def __init__(self):
        self.buf = bytearray()
        self.overflow = False

    def feed(self, data: bytes) -> Iterator[Frame | ProtocolError]:
        for b in data:
            if b != 0:
                if len(self.buf) < self.MAX_ENCODED:
                    self.buf.append(b)
                else:
                    self.overflow = True
                continue
            enc, over = bytes(self.buf), self.overflow
            self.buf.clear()
            self.overflow = False
            if not enc and not over:
                continue                         # empty frame: delimiter run, used to resync
            yield self._decode(enc, over)

    @staticmethod
    def _decode(enc: bytes, overflow: bool) -> Frame | ProtocolError:
        n = PROTOCOL.nack
        if overflow:
            return ProtocolError(n["LENGTH"], "frame longer than the maximum")
        try:
            raw = cobs.decode(enc)
        except cobs.DecodeError as e:
            return ProtocolError(n["FRAMING"], f"COBS: {e}")
        if len(raw) < HEADER_SIZE + CRC_SIZE:
            return ProtocolError(n["LENGTH"], f"frame of {len(raw)} bytes is shorter than its header")
        if len(raw) > HEADER_SIZE + PROTOCOL.max_payload + CRC_SIZE:
            return ProtocolError(n["LENGTH"], "frame longer than the maximum")
        t, s, ln = raw[0], raw[1], raw[2]
        if ln != len(raw) - HEADER_SIZE - CRC_SIZE:
            e = ProtocolError(n["LENGTH"], f"length field {ln} but {len(raw) - 5} payload bytes")
            e.ref_type, e.ref_seq = t, s
            return e
        if crc16(raw[:-2]) != int.from_bytes(raw[-2:], "big"):
            e = ProtocolError(n["CRC"], "CRC mismatch")
            e.ref_type, e.ref_seq = t, s
            return e
        return Frame(t, s, raw[HEADER_SIZE:-CRC_SIZE])
