"""The host link's protocol definition: ``data/protocol.toml`` read at run time (messages, their
fields and ranges, the NACK reasons, the states and event codes), ``PROTOCOL`` the loaded one.

One definition of every message lives in ``data/protocol.toml``; its C side and docs/protocol.md
are generated from the same file by ``marcha.codegen.protocol``. The codec of the frames and
payloads is marcha.device.codec, the client marcha.device.link.
"""
from __future__ import annotations

import struct
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

PROTOCOL_FILE = Path(__file__).resolve().parents[1] / "data" / "protocol.toml"

_FMT = {"u8": "B", "u16": "H", "u32": "I", "i8": "b", "i16": "h", "i32": "i"}
_RANGE = {"u8": (0, 255), "u16": (0, 65535), "u32": (0, 2**32 - 1), "i8": (-128, 127), "i16": (-32768, 32767),
          "i32": (-2**31, 2**31 - 1)}


# ------------------------------------------------------------------ protocol definition
@dataclass
class Field:
    name: str
    type: str
    min: int | None = None
    max: int | None = None
    count: str | None = None
    max_count: int = 0
    doc: str = ""

    @property
    def is_array(self) -> bool:
        """A variable array `type[]` with its count field (at most one, last in its message)."""
        return self.type.endswith("[]")

    @property
    def fixed(self) -> int:
        """Elements of a fixed array `type[N]` (always N on the wire), 0 for a scalar or variable array."""
        if self.type.endswith("]") and not self.is_array:
            return int(self.type[self.type.index("[") + 1:-1])
        return 0

    @property
    def base(self) -> str:
        return self.type[:self.type.index("[")] if "[" in self.type else self.type

    @property
    def wire_size(self) -> int:
        """Bytes of a scalar or fixed array (a variable array: of one element)."""
        return self.size * (self.fixed or 1)

    @property
    def fmt(self) -> str:
        """The struct format character of one element."""
        return _FMT[self.base]

    @property
    def size(self) -> int:
        return struct.calcsize("<" + self.fmt)

    @property
    def limits(self) -> tuple[int, int]:
        """(min, max) of a value: the field's own range, else its type's."""
        lo, hi = _RANGE[self.base]
        return (lo if self.min is None else self.min), (hi if self.max is None else self.max)


@dataclass
class Message:
    name: str
    id: int
    dir: str
    fields: list[Field]
    doc: str = ""

    @property
    def fixed_size(self) -> int:
        return sum(f.wire_size for f in self.fields if not f.is_array)

    @property
    def max_size(self) -> int:
        return sum(f.size * f.max_count if f.is_array else f.wire_size for f in self.fields)


# HELLO.store_status / EVENT BOOT value: what the firmware found in its EEPROM parameter record
STORE_STATUS = {0: "stored parameters loaded", 1: "no stored parameters (blank store), defaults loaded",
                2: "stored parameters CORRUPT, defaults loaded",
                3: "the older stored parameter set loaded: the newer record is unusable (a save cut short by a "
                   "power loss, or a damaged EEPROM cell); `marcha upload --persist` writes it again"}


@dataclass
class Protocol:
    version: int
    max_payload: int
    max_param_values: int
    param_groups: list[str]
    nack: dict[str, int]
    state: dict[str, int]
    event: dict[str, int]
    app_params: list[dict]
    messages: list[Message]
    servo_error_bits: list[str] = field(default_factory=list)
    servo_results: list[str] = field(default_factory=list)
    cycles_source: dict[str, int] = field(default_factory=dict)
    sensor_fault: dict[str, int] = field(default_factory=dict)
    end_reason: dict[str, int] = field(default_factory=dict)
    fall_cause: dict[str, int] = field(default_factory=dict)
    walk: dict[str, int] = field(default_factory=dict)
    by_name: dict[str, Message] = field(default_factory=dict)
    by_id: dict[int, Message] = field(default_factory=dict)

    def __post_init__(self):
        self.by_name = {m.name: m for m in self.messages}
        self.by_id = {m.id: m for m in self.messages}

    def reason_name(self, code: int) -> str:
        return {v: k for k, v in self.nack.items()}.get(code, f"reason {code}")

    def state_name(self, code: int) -> str:
        return {v: k for k, v in self.state.items()}.get(code, f"state {code}")

    def store_status_name(self, code: int) -> str:
        """The parameter store status of HELLO and the BOOT event in words (protocol.toml, event BOOT)."""
        return STORE_STATUS.get(code, f"unknown store status {code}")

    def event_name(self, code: int) -> str:
        return {v: k for k, v in self.event.items()}.get(code, f"event {code}")

    def end_reason_name(self, code: int) -> str:
        """STATUS.end_reason as its protocol.toml name (NONE, WALK_DONE, STOP, LINK_LOST, ...)."""
        return {v: k for k, v in self.end_reason.items()}.get(code, f"end reason {code}")

    def cycles_source_name(self, code: int) -> str:
        """HELLO_REPLY.cycles_source as its protocol.toml name (CPU, SIMULATED, HOST_NS, CLOCK_US)."""
        return {v: k for k, v in self.cycles_source.items()}.get(code, f"cycles source {code}")

    def sensor_fault_name(self, code: int) -> str:
        """EVENT SENSOR_FAULT.value / STATUS.imu_fault as its protocol.toml name (IMU_NACK_ADDR, SOLE_OPEN...)."""
        return {v: k for k, v in self.sensor_fault.items()}.get(code, f"sensor fault {code}")


def load_protocol(path: Path = PROTOCOL_FILE) -> Protocol:
    with open(path, "rb") as f:
        d = tomllib.load(f)
    msgs = []
    for m in d["message"]:
        fields = [Field(**f) for f in m.get("fields", [])]
        for f in fields:
            if f.base not in _FMT:
                raise ValueError(f"{m['name']}.{f.name}: unknown type {f.type!r}")
            if f.is_array and (f.count is None or f.max_count <= 0):
                raise ValueError(f"{m['name']}.{f.name}: an array needs count and max_count")
            if f.is_array and f is not fields[-1]:
                raise ValueError(f"{m['name']}.{f.name}: a variable array must be the last field")
        msgs.append(Message(name=m["name"], id=m["id"], dir=m["dir"], fields=fields, doc=m.get("doc", "")))
    p = Protocol(version=d["version"], max_payload=d["max_payload"], max_param_values=d["max_param_values"],
                 param_groups=d["param_groups"], nack=d["nack"], state=d["state"], event=d["event"],
                 app_params=d["app_param"], messages=msgs, servo_error_bits=d.get("servo_error_bits", []),
                 servo_results=d.get("servo_results", []), cycles_source=d.get("cycles_source", {}),
                 sensor_fault=d.get("sensor_fault", {}), end_reason=d.get("end_reason", {}),
                 fall_cause=d.get("fall_cause", {}),
                 walk=d.get("walk", {}))
    for m in msgs:
        if m.max_size > p.max_payload:
            raise ValueError(f"{m.name}: up to {m.max_size} bytes, more than max_payload {p.max_payload}")
    if len({m.id for m in msgs}) != len(msgs):
        raise ValueError("duplicate message id")
    return p


PROTOCOL = load_protocol()


def cycles_unit(hello: dict) -> tuple[float, str]:
    """LOG.cycles per microsecond of device time, and their name, as the device's HELLO_REPLY says
    (cycles_hz, cycles_source): the Teensy counts CPU cycles (72 MHz); the SITL with --clock model
    (physics mode) simulated 72 MHz cycles of its modelled planner costs; with --clock host host
    nanoseconds (its simulated clock runs 1:1 with them while the planner works, at any --speed)."""
    hz = int(hello["cycles_hz"])
    src = PROTOCOL.cycles_source_name(int(hello["cycles_source"]))
    mhz = f"{hz / 1e6:g} MHz"
    name = {"CPU": f"CPU cycles ({mhz})",
            "SIMULATED": f"simulated CPU cycles ({mhz}, SITL --clock model)",
            "HOST_NS": "host ns (SITL --clock host)" if hz == 1_000_000_000 else f"host clock counts ({mhz})",
            "CLOCK_US": f"CPU cycles ({mhz}, from the us clock)"}.get(src, f"{src} ({mhz})")
    return hz / 1e6, name
