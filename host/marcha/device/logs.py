"""Walk logs: the CSV that `marcha walk` writes, and read back (the ZMP its joints played and the
support polygons: marcha.device.log_zmp; their summary figures and plots: marcha.device.log_report).

Log CSV (one row per LOG record of the host link, docs/protocol.md; the array field q_bam16 as
ten columns q_bam16_0 .. q_bam16_9)::

    # marcha walk log                      comment lines start with '#'
    # key: value                           metadata (port, firmware, params file, budget, ...)
    index,time_us,step,instant,flags,zmp_ref_x_um,...   the LOG message's field names, in order
    0,10000,0,0,1,...
    # records_received: 2480               trailer: LOG records the host received,
    # records_produced: 2480               the device produced (STATUS.log_seq; "at least N" when
    # records_lost: 0                      the link dropped), lost (produced - received) and
    # records_dropped: 0                   dropped at the source (STATUS.log_dropped, "unknown")
    # end: <why the walk ended>            the last line: 'walk done', 'stopped', 'link lost ...'

LOG.index is numbered at the source (+1 per record produced, sent or dropped), so a gap in the
index column is a lost record; the trailer also counts the records lost after the last one received.

Units are the protocol's: lengths in micrometres, time in microseconds, fitness in the
optimizer's units (um), cycles as the firmware counts them. The plots convert to mm and s.
A log cut short by a dropped link is still a complete CSV: every row is written and flushed as
its record arrives, so the file holds every record received.
"""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


REQUIRED = ("index", "time_us", "step", "instant", "flags", "zmp_ref_x_um", "zmp_ref_y_um",
            "zmp_before_x_um", "zmp_before_y_um", "zmp_after_x_um", "zmp_after_y_um",
            "fitness", "generations", "cycles")


FLAG_OPTIMIZED, FLAG_GATE_KEPT, FLAG_PLAN_LATE, FLAG_START_STOP = 1, 2, 4, 8
FLAG_DEGRADED = 0x20   # the window's evaluation budget capped the instant's GA (lib/app's planner)


Q_FIELD = "q_bam16"                       # LOG's joint angles: signed bam16 (65536 = one turn)


JOINTS = 10                               # right q1..q5, left q1..q5


Q_COLUMNS = tuple(f"{Q_FIELD}_{j}" for j in range(JOINTS))    # one CSV column per joint


RAD_PER_BAM16 = 2.0 * np.pi / 65536.0
# LOG.est_flags (protocol 6, lib/estimator EST_F_*)
EST_ATTITUDE, EST_SOLES, EST_ZMP, EST_LEFT, EST_KIN_SUPPORT, EST_LOADED_R, EST_LOADED_L, EST_COM = (1 << i for i in range(8))


class LogError(ValueError):
    pass


def unwrap_us(t: np.ndarray) -> np.ndarray:
    """The device's 32-bit microsecond clock (LOG.time_us wraps every 2^32 us = 71.6 min) as a
    running int64 time from the first record: each step is taken modulo 2^32, so a walk across the
    wrap keeps its spacing (a step of more than 2^31 us between two records would read backwards:
    no walk has one)."""
    t = np.asarray(t, dtype=np.int64)
    if len(t) < 2:
        return t.copy()
    d = np.diff(t) % (1 << 32)
    d = np.where(d >= 1 << 31, d - (1 << 32), d)
    return np.concatenate([t[:1], t[0] + np.cumsum(d)])


@dataclass
class WalkLog:
    path: str
    meta: dict[str, str]
    columns: dict[str, np.ndarray]
    end: str | None = None
    notes: list[str] = field(default_factory=list)

    def __post_init__(self):
        # every figure and plot works on a time that does not wrap (the CSV keeps the device's)
        if self.columns and "time_us" in self.columns:
            self.columns = dict(self.columns, time_us=unwrap_us(self.columns["time_us"]))

    def __len__(self) -> int:
        return len(self.columns["index"]) if self.columns else 0

    def mm(self, name: str) -> np.ndarray:
        return self.columns[name].astype(float) / 1000.0

    @property
    def t_s(self) -> np.ndarray:
        return self.columns["time_us"].astype(float) / 1e6

    def records(self) -> dict:
        """LOG records produced / lost / dropped: the trailer's counts when the log has them (the
        device's STATUS at the end), else what the index column shows (gaps, from index 0)."""
        n = len(self)
        idx = self.columns["index"] if self.columns else np.zeros(0, dtype=np.int64)
        seen_produced = int(idx.max()) + 1 if n else 0
        out = {"received": n, "produced": max(seen_produced, n), "lost": max(seen_produced, n) - n,
               "dropped": None, "produced_known": False}
        p = self.meta.get("records_produced", "")
        if p.isdigit():
            out.update(produced=int(p), lost=int(p) - n, produced_known=True)
        elif p.startswith("at least ") and p[9:].isdigit():
            out.update(produced=max(int(p[9:]), n), lost=max(int(p[9:]), n) - n)
        d = self.meta.get("records_dropped", "")
        if d.isdigit():
            out["dropped"] = int(d)
        return out

    def angles_rad(self) -> np.ndarray | None:
        """The records' joint angles (n, 10) rad (LOG.q_bam16), None for a log without them (protocol < 5)."""
        if not all(c in self.columns for c in Q_COLUMNS):
            return None
        return np.stack([self.columns[c] for c in Q_COLUMNS], axis=1).astype(float) * RAD_PER_BAM16

    def zmp_error_mm(self, which: str) -> np.ndarray:
        dx = self.mm(f"zmp_{which}_x_um") - self.mm("zmp_ref_x_um")
        dy = self.mm(f"zmp_{which}_y_um") - self.mm("zmp_ref_y_um")
        return np.hypot(dx, dy)


def read_log(path: str | Path) -> WalkLog:
    """Read and check a walk log; raises LogError naming the line and the problem."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise LogError(f"{path}: cannot read: {e}") from None
    meta: dict[str, str] = {}
    end = None
    data_lines: list[tuple[int, str]] = []
    for n, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            body = s[1:].strip()
            if ":" in body:
                k, v = body.split(":", 1)
                k, v = k.strip(), v.strip()
                if k == "end":
                    end = v
                else:
                    meta[k] = v
            continue
        data_lines.append((n, line))
    if not data_lines:
        raise LogError(f"{path}: no header row")
    rows = list(csv.reader(io.StringIO("\n".join(l for _, l in data_lines))))
    header = rows[0]
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise LogError(f"{path}:{data_lines[0][0]}: missing column(s) {', '.join(missing)}")
    vals = []
    for (n, _), row in zip(data_lines[1:], rows[1:]):
        if len(row) != len(header):
            raise LogError(f"{path}:{n}: {len(row)} fields, the header has {len(header)}")
        try:
            vals.append([int(v) for v in row])
        except ValueError:
            raise LogError(f"{path}:{n}: a field is not an integer") from None
    arr = np.array(vals, dtype=np.int64).reshape(len(vals), len(header))
    cols = {h: arr[:, i] for i, h in enumerate(header)}
    present = [c for c in Q_COLUMNS if c in header]
    if present and len(present) != JOINTS:
        raise LogError(f"{path}:{data_lines[0][0]}: {len(present)} of the {JOINTS} joint-angle columns "
                       f"{Q_COLUMNS[0]}..{Q_COLUMNS[-1]}")
    for c in present:
        bad = np.flatnonzero((cols[c] < -32768) | (cols[c] > 32767))
        if len(bad):
            raise LogError(f"{path}:{data_lines[1 + int(bad[0])][0]}: {c} = {int(cols[c][bad[0]])} is outside "
                           f"-32768..32767 (signed bam16)")
    log = WalkLog(str(path), meta, cols, end)
    idx = cols["index"]
    if len(idx) and np.any(np.diff(idx) != 1):
        gaps = int(np.sum(np.diff(idx) != 1))
        missing = int(np.sum(np.maximum(np.diff(idx) - 1, 0)))
        log.notes.append(f"{gaps} gap(s) in the record index ({missing} record(s) missing between them)")
    return log


# ---------------------------------------------------------------- writing
def log_fields() -> list[str]:
    """The CSV columns: the LOG message's fields in order, a fixed array one column per element
    (``q_bam16_0`` .. ``q_bam16_9``)."""
    from marcha.device.protocol import PROTOCOL
    out = []
    for f in PROTOCOL.by_name["LOG"].fields:
        out += [f"{f.name}_{j}" for j in range(f.fixed)] if f.fixed else [f.name]
    return out


def estimate_columns() -> list[str]:
    """The CSV columns of protocol 6's state estimate (LOG's fields after the joint angles)."""
    from marcha.device.protocol import PROTOCOL
    fields = PROTOCOL.by_name["LOG"].fields
    i = [f.name for f in fields].index(Q_FIELD)
    out = []
    for f in fields[i + 1:]:
        out += [f"{f.name}_{j}" for j in range(f.fixed)] if f.fixed else [f.name]
    return out


def flat_record(rec: dict) -> dict:
    """A LOG record (marcha.device.codec.unpack's dict: arrays as lists) with one key per CSV column; a
    record without the state estimate (protocol 5) has it as 0: est_flags 0, nothing valid."""
    out = {}
    for k, v in rec.items():
        if isinstance(v, (list, tuple)):
            out.update({f"{k}_{j}": x for j, x in enumerate(v)})
        else:
            out[k] = v
    if "est_flags" not in out:
        out.update({k: 0 for k in estimate_columns() if k not in out})
    return out


class CsvLog:
    """Writes LOG records as they arrive, one flushed line each (the file is always parseable)."""

    def __init__(self, path: Path, meta: dict[str, str]):
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.f = open(path, "w", newline="", encoding="utf-8")
        self.f.write("# marcha walk log\n")
        for k, v in meta.items():
            self.f.write(f"# {k}: {v}\n")
        self.fields = log_fields()
        self.w = csv.writer(self.f, lineterminator="\n")
        self.w.writerow(self.fields)
        self.f.flush()
        self.n = 0
        self.last: dict | None = None

    def add(self, rec: dict) -> None:
        rec = flat_record(rec)
        self.w.writerow([rec[k] for k in self.fields])
        self.f.flush()
        self.n += 1
        self.last = rec

    def note(self, key: str, text: str) -> None:
        """A '# key: text' comment line (events), written and flushed in arrival order."""
        self.f.write(f"# {key}: {' '.join(text.split())}\n")
        self.f.flush()

    def close(self, end: str, records: dict | None = None) -> None:
        """The trailer: the record counts (marcha.cli.walk.record_count) and why the walk ended."""
        if records is not None:
            self.f.write(f"# records_received: {records['received']}\n")
            self.f.write(f"# records_produced: {'' if records['produced_known'] else 'at least '}"
                         f"{records['produced']}\n")
            self.f.write(f"# records_lost: {records['lost']}\n")
            d = records["dropped"]
            self.f.write(f"# records_dropped: {'unknown' if d is None else d}\n")
        self.f.write(f"# end: {' '.join(end.split())}\n")
        self.f.close()


# ---------------------------------------------------------------- the walk's gait reference
def gait_from_log(log: WalkLog):
    """The GaitParams the walk used, from the log's `gait_c_values` metadata (None if absent)."""
    from marcha.gait import params as P
    text = log.meta.get("gait_c_values")
    if not text:
        return None
    vals = [int(v) for v in text.split()]
    specs = P.SPECS["gait"]
    if len(vals) != len(specs):
        return None
    try:
        return P.make("gait", {s.name: s.from_c(v) for s, v in zip(specs, vals)})
    except P.ParamError:
        return None


def from_records(records: list[dict], meta: dict[str, str] | None = None, end: str | None = None,
                 path: str = "(records)") -> WalkLog:
    """A WalkLog of LOG records in memory (the dicts marcha.device.link.Client collects)."""
    names = log_fields()
    flat = [flat_record(r) for r in records]
    arr = np.array([[int(r[k]) for k in names] for r in flat], dtype=np.int64).reshape(len(records), len(names))
    return WalkLog(path, dict(meta or {}), {k: arr[:, i] for i, k in enumerate(names)}, end)
