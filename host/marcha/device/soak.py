"""The soak: the firmware (SITL, --speed 0, model clock) walking continuously for a long stretch of
its own time while the host reconnects every few minutes, checking that no LOG record is lost, no
fault or late plan happens and no memory drifts (docs/testing.md "Soak"; `make soak`,
`marcha soak`).

Walks of `steps` steps follow each other back to back (PLAN, START, WALK_DONE, PLAN, ...). Every
`reconnect_s` of simulated time the host drops its connection and makes a new one, wherever the
walk is: the old client stops reading at a frame boundary and closes the port, a new port and
client open on the pty (without pyserial's input flush, so the bytes in flight are the new
client's, as for a host that takes over a running walk) and HELLO again; the firmware's walk goes
on through it (a HELLO mid-walk re-handshakes, the keep-alive resumes within the link timeout).
The clock starts 10 min before 2^31 us by default, so an hour crosses both 2^31 and 2^32 us of
the firmware's 32-bit clock. Memory: the SITL's and this process's resident set (VmRSS, Linux
/proc) at every reconnect.
"""
from __future__ import annotations

import os
import tempfile
import time
from collections import Counter
from pathlib import Path

import serial

from marcha.device.link import Client, LinkError
from marcha.device.protocol import PROTOCOL
from marcha.device.sitl import Sitl

S = PROTOCOL.state
WRAP = 1 << 32
DEFAULT_CLOCK_START = (1 << 31) - 600_000_000      # 10 min before 2^31 us: an hour crosses 2^31 and 2^32


def rss_kb(pid: int | None = None) -> int:
    """Resident set size of a process (this one by default), KB; -1 where /proc is not there."""
    try:
        for line in Path(f"/proc/{pid or 'self'}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        pass
    return -1


def open_port(path: str, flush: bool) -> serial.Serial:
    """A pyserial port on path; flush=False keeps what is waiting in its input queue (pyserial's
    open() flushes it: a host taking over a running walk would throw away the records in flight)."""
    ser = serial.serial_for_url(path, baudrate=115200, timeout=0.05, write_timeout=2.0, do_not_open=True)
    if not flush and hasattr(ser, "_reset_input_buffer"):
        ser._reset_input_buffer = lambda: None
    ser.open()
    return ser


class _Soak:
    def __init__(self, sitl: Sitl, steps: int, echo):
        self.sitl, self.steps, self.echo = sitl, steps, echo
        self.ser: serial.Serial | None = None
        self.client: Client | None = None
        self.records = self.lost = self.dropped = self.walks = self.reconnects = 0
        self.retries = self.keepalives = self.host_rx_errors = 0
        self.ends: Counter = Counter()
        self.faults: list[str] = []
        self.next_index = 0              # the next LOG.index of the walk in progress
        self.walking = False
        self.gaps: list[str] = []
        self.t_prev = None               # device clock (unwrapped)
        self.t_unwrapped = 0
        self.wraps = 0
        self.memory: list[tuple[float, int, int]] = []    # (simulated s, SITL RSS KB, host RSS KB)

    # -------------------------------------------------------------- connection
    def connect(self, first: bool) -> None:
        self.ser = open_port(self.sitl.path, flush=first)
        self.client = Client(self.ser, timeout=2.0)
        self.client.hello()
        self.client.start_keepalive(0.2)

    def disconnect(self) -> None:
        if self.client is not None:
            self.client.close(at_frame_boundary=True)
            self.drain()
            self.retries += self.client.retries
            self.keepalives += self.client.keepalives
            self.host_rx_errors += len(self.client.rx_errors)
            self.client = None
        if self.ser is not None:
            self.ser.close()
            self.ser = None

    # -------------------------------------------------------------- records, clock
    def drain(self) -> None:
        c = self.client
        n = len(c.logs)
        for r in c.logs[:n]:
            if r["index"] != self.next_index:
                self.gaps.append(f"walk {self.walks}: index {r['index']} after {self.next_index - 1}")
                self.lost += max(0, r["index"] - self.next_index)
            self.next_index = r["index"] + 1
            self.records += 1
        del c.logs[:n]

    def clock(self, t_us: int) -> float:
        """Simulated seconds since the soak began (the 32-bit device clock unwrapped)."""
        if self.t_prev is not None:
            d = (t_us - self.t_prev) % WRAP
            if t_us < self.t_prev:
                self.wraps += 1
            self.t_unwrapped += d
        self.t_prev = t_us
        return self.t_unwrapped / 1e6

    def status(self) -> dict:
        st = self.client.status()
        self.drain()
        return st

    def end_walk(self, st: dict) -> None:
        """The walk in progress is over: its records all received (LOG.index 0..log_seq - 1)?"""
        self.drain()
        if st["log_seq"] != self.next_index:
            self.lost += max(0, st["log_seq"] - self.next_index)
            self.gaps.append(f"walk {self.walks}: {self.next_index} of {st['log_seq']} records")
        self.dropped += st["log_dropped"]
        reason = PROTOCOL.end_reason_name(st["end_reason"])
        self.ends[reason] += 1
        if st["fault_id"] or reason in ("FAULT", "LINK_LOST", "ESTOP", "ESTOP_INPUT"):
            self.faults.append(f"walk {self.walks}: {reason} (fault {st['fault_id']} 0x{st['fault_code']:02X})")
        if st["plans_late"]:
            self.faults.append(f"walk {self.walks}: {st['plans_late']} plans late")
        self.walking = False


def run_soak(sim_seconds: float = 3600.0, reconnect_s: float = 180.0, steps: int = 200,
             clock_start: int = DEFAULT_CLOCK_START, echo=print, binary: Path | None = None,
             real_timeout_s: float | None = None) -> dict:
    """Walk for sim_seconds of the firmware's time with a reconnect every reconnect_s; returns the
    figures (see `format_soak`). real_timeout_s: give up after that much real time (None: 20 x the
    time at the speed a default walk runs)."""
    t_real0 = time.monotonic()
    limit = real_timeout_s if real_timeout_s is not None else max(120.0, sim_seconds / 5.0)
    with tempfile.TemporaryDirectory() as d:
        sitl = Sitl(binary=binary, eeprom=Path(d) / "eeprom.bin", speed=0.0, clock="model",
                    clock_start=clock_start).start()
        k = _Soak(sitl, steps, echo)
        try:
            k.connect(first=True)
            c = k.client
            gait = c.get_params(0)
            from marcha.gait.paramfile import field_names
            gait[field_names("gait").index("k")] = steps
            c.set_params(0, gait)
            c.command("TORQUE", on=1)
            t0_sim = k.clock(k.status()["time_us"])
            last_connect = t0_sim
            k.memory.append((0.0, rss_kb(sitl.proc.pid), rss_kb()))
            rx_errors0 = None
            st = k.status()
            sim = 0.0
            last_echo = 0.0
            while True:
                if time.monotonic() - t_real0 > limit:
                    raise RuntimeError(f"the soak took more than {limit:.0f} s of real time at {sim:.0f} s simulated")
                st = k.status()
                if rx_errors0 is None:
                    rx_errors0 = st["rx_errors"]
                sim = k.clock(st["time_us"]) - t0_sim
                if k.walking and st["state"] in (S["IDLE"], S["FAULT"], S["ESTOP"], S["FALLEN"]):
                    k.end_walk(st)
                if sim >= sim_seconds and not k.walking:
                    break
                if sim >= sim_seconds and st["state"] == S["WALKING"]:
                    k.client.command("STOP")          # the hour is over: end the walk in progress, count it
                elif not k.walking and st["state"] == S["IDLE"]:
                    k.client.command("PLAN")
                    k.client.wait_for(lambda s_: s_["state"] in (S["READY"], S["IDLE"], S["FAULT"]), timeout=60,
                                      poll=0.01)
                    k.drain()                          # the last walk's records are all in (it is over)
                    k.next_index = 0                   # the next record is this walk's first: index 0
                    k.walks += 1
                    k.walking = True
                    k.client.command("START")
                if sim - (last_connect - t0_sim) >= reconnect_s:
                    k.disconnect()
                    k.memory.append((sim, rss_kb(sitl.proc.pid), rss_kb()))
                    k.connect(first=False)
                    k.reconnects += 1
                    last_connect = t0_sim + sim
                if sim - last_echo >= 300.0:
                    last_echo = sim
                    echo(f"soak: {sim:7.0f} s simulated, {time.monotonic() - t_real0:6.1f} s real, walk {k.walks}, "
                         f"{k.records} records, {k.lost} lost, {k.reconnects} reconnects")
                time.sleep(0.02)
            final = k.status()
            k.memory.append((sim, rss_kb(sitl.proc.pid), rss_kb()))
            k.disconnect()
        finally:
            k.disconnect()
            sitl.stop()
    mem = k.memory
    warm = [m for m in mem if m[0] >= min(sim_seconds / 4.0, mem[-1][0])] or mem
    return {"sim_s": sim, "real_s": time.monotonic() - t_real0, "clock_start": clock_start,
            "wraps": k.wraps, "steps": steps, "walks": k.walks, "ends": dict(k.ends), "records": k.records,
            "lost": k.lost, "dropped": k.dropped, "gaps": k.gaps[:5], "faults": k.faults[:5], "n_faults": len(k.faults),
            "reconnects": k.reconnects, "reconnect_s": reconnect_s, "retries": k.retries,
            "keepalives": k.keepalives, "host_rx_errors": k.host_rx_errors,
            "device_rx_errors": final["rx_errors"] - (rx_errors0 or 0), "tick_late_max_us": final["tick_late_max_us"],
            "ticks": final["ticks"], "memory": mem,
            "sitl_rss_growth_kb": warm[-1][1] - warm[0][1], "host_rss_growth_kb": warm[-1][2] - warm[0][2]}


SITL_RSS_DRIFT_KB = 64       # the firmware is static (no heap): its process may touch a few more pages, no more
HOST_RSS_DRIFT_KB = 8192     # the host's Python process: allocator noise, not a leak of records


def soak_ok(r: dict) -> bool:
    return (r["lost"] == 0 and r["dropped"] == 0 and r["n_faults"] == 0 and r["host_rx_errors"] == 0
            and r["device_rx_errors"] == 0 and r["sitl_rss_growth_kb"] <= SITL_RSS_DRIFT_KB
            and r["host_rss_growth_kb"] <= HOST_RSS_DRIFT_KB)


def format_soak(r: dict) -> list[str]:
    start = r["clock_start"]
    wraps = {2 ** 31: "2^31", 2 ** 32: "2^32"}
    crossed = [name for edge, name in wraps.items() if start < edge <= start + r["sim_s"] * 1e6]
    mem = r["memory"]
    ends = ", ".join(f"{v} {k}" for k, v in sorted(r["ends"].items()))
    lines = [
        f"soak: {r['sim_s']:.0f} s of SITL time (--speed 0, model clock; the firmware clock from {start} us, "
        f"crossing {' and '.join(crossed) or 'no wrap'}) in {r['real_s']:.0f} s of real time",
        f"walks: {r['walks']} of {r['steps']} steps back to back ({ends}); LOG records: {r['records']:,} received, "
        f"{r['lost']} lost, {r['dropped']} dropped at the source",
        f"faults and late plans: {r['n_faults']}; bad frames: {r['device_rx_errors']} at the device, "
        f"{r['host_rx_errors']} at the host; worst tick lateness {r['tick_late_max_us']} us over {r['ticks']:,} ticks",
        f"host reconnects: {r['reconnects']} (every {r['reconnect_s']:g} s of SITL time, mid-walk); requests asked "
        f"again: {r['retries']}; keep-alives sent: {r['keepalives']:,}",
        f"memory (VmRSS at each reconnect): SITL {mem[0][1]:,} -> {mem[-1][1]:,} KB (growth after the first quarter "
        f"{r['sitl_rss_growth_kb']} KB, allowed {SITL_RSS_DRIFT_KB}), host {mem[0][2]:,} -> {mem[-1][2]:,} KB "
        f"(growth {r['host_rss_growth_kb']} KB, allowed {HOST_RSS_DRIFT_KB})",
    ]
    for g in r["gaps"] + r["faults"]:
        lines.append(f"  {g}")
    lines.append("soak: PASS" if soak_ok(r) else "soak: FAIL")
    return lines
