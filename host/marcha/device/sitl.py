"""Start and stop the SITL firmware (build/native/marcha_sitl) and talk to it over its pty.

    with Sitl(speed=20) as s:            # builds with `make sitl` if needed
        c = s.client()                   # a marcha.device.link.Client on the pty
        c.hello()
        s.control("fault 13 overload")   # test hooks of the simulated bus
"""
from __future__ import annotations

import select
import subprocess
import sys
import time
from pathlib import Path

import serial

from marcha.device.link import Client

REPO = Path(__file__).resolve().parents[3]
BINARY = REPO / "build" / "native" / "marcha_sitl"


def build(binary: Path = BINARY) -> Path:
    """`make sitl` (incremental): the SITL binary from the committed sources."""
    subprocess.run(["make", "-s", "-C", str(REPO), "sitl"], check=True, capture_output=True, text=True)
    if not binary.exists():
        raise RuntimeError(f"make sitl did not produce {binary}")
    return binary


PHYSICS_CMD = f"{sys.executable} -m marcha.physics.bridge"   # the project's MuJoCo world (lockstep server)


class Sitl:
    """physics: None (lib/dxl_sim's kinematic servos), True (the project's physics world,
    PHYSICS_CMD) or a command line of another lockstep server. clock: "model" (deterministic,
    LOG.cycles in simulated 72 MHz cycles) or "host"; default "model" with physics, else "host".
    speed 0: as fast as possible with flow control (the simulated clock waits for the host).
    link_baud / tx_ring: a host link of at most link_baud / 10 bytes per simulated second and a
    transmit buffer of tx_ring bytes (None: the SITL's defaults, unlimited and 65536).
    clock_start: the simulated clock's first value in us (the 32-bit clock wraps at 2^32: start
    near 2^31 or 2^32 to cross it). eeprom_cut: a power cut after that many changed EEPROM bytes
    of a save (the SITL then exits with code 75)."""

    def __init__(self, eeprom: Path | str | None = None, speed: float = 1.0, legacy: bool = False,
                 binary: Path | None = None, timeout: float = 2.0, physics: bool | str | None = None,
                 clock: str | None = None, link_baud: int | None = None, tx_ring: int | None = None,
                 clock_start: int | None = None, eeprom_cut: int | None = None):
        self.binary = Path(binary) if binary else build()
        self.eeprom = Path(eeprom) if eeprom else REPO / "build" / "native" / "sitl_eeprom.bin"
        self.speed = speed
        self.legacy = legacy
        self.physics = PHYSICS_CMD if physics is True else (physics or None)
        self.clock = clock or ("model" if self.physics else "host")
        self.timeout = timeout
        self.link_baud, self.tx_ring = link_baud, tx_ring
        self.clock_start, self.eeprom_cut = clock_start, eeprom_cut
        self.proc: subprocess.Popen | None = None
        self.port: serial.Serial | None = None
        self.path: str | None = None
        self._client: Client | None = None

    def start(self) -> "Sitl":
        args = [str(self.binary), "--eeprom", str(self.eeprom), "--speed", str(self.speed)]
        if self.legacy:
            args.append("--legacy")
        if self.physics:
            args += ["--physics", self.physics]
        args += ["--clock", self.clock]
        if self.link_baud is not None:
            args += ["--link-baud", str(int(self.link_baud))]
        if self.tx_ring is not None:
            args += ["--tx-ring", str(int(self.tx_ring))]
        if self.clock_start is not None:
            args += ["--clock-start", str(int(self.clock_start))]
        if self.eeprom_cut is not None:
            args += ["--eeprom-cut", str(int(self.eeprom_cut))]
        self.proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
        line = self._readline(60.0 if self.physics else 5.0)
        if not line.startswith("PTY "):
            self.stop()
            raise RuntimeError(f"SITL did not print its pty: {line!r}")
        self.path = line.split(None, 1)[1].strip()
        self.port = serial.Serial(self.path, 115200, timeout=0.05)
        return self

    def _readline(self, timeout: float) -> str:
        assert self.proc and self.proc.stdout
        r, _, _ = select.select([self.proc.stdout], [], [], timeout)
        if not r:
            raise TimeoutError("no line from the SITL")
        line = self.proc.stdout.readline()
        if not line and self.proc.poll() is not None:
            raise RuntimeError(f"the SITL exited with code {self.proc.returncode}")
        return line

    def client(self) -> Client:
        if self._client is None:
            self._client = Client(self.port, timeout=self.timeout)
        return self._client

    def control(self, line: str) -> str:
        """Send one control line (see firmware/sitl/sitl_main.c) and return the SITL's answer."""
        assert self.proc and self.proc.stdin
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        return self._readline(self.timeout).strip()

    def positions(self) -> dict[int, tuple[int, int]]:
        """{servo id: (present position, goal position)} of the simulated servos."""
        ans = self.control("pos")
        out = {}
        for item in ans.split()[1:]:
            k, *v = item.split(":")
            if k.isdigit():
                out[int(k)] = (int(v[0]), int(v[1]))
        return out

    def world(self) -> dict | None:
        """The physics' last torso pose (physics mode): {t_s, frame, torso_m (x, y, z), rpy_deg}, or None."""
        ans = self.control("world").split()
        if len(ans) < 2 or ans[1] == "none":
            return None
        kv = dict(w.split(":", 1) for w in ans[1:])
        out = {"t_s": int(kv["t_us"]) / 1e6, "frame": int(kv["frame"])}
        if "torso_um" in kv:
            out["torso_m"] = tuple(int(v) / 1e6 for v in kv["torso_um"].split(","))
            out["rpy_deg"] = tuple(int(v) / 1e6 for v in kv["rpy_udeg"].split(","))
        return out

    # ---------------------------------------------------------------- the simulated sensors (lib/sensor_sim)
    def i2c_write(self, addr: int, data: bytes) -> int:
        """A write on the application's I2C port (register address first); the port's result (0 ok, < 0 a
        MPU6050_I2C_* code)."""
        ans = self.control("i2c w " + " ".join(f"{b:02x}" for b in bytes([addr]) + bytes(data))).split()
        if len(ans) < 2 or ans[0] != "I2C":
            raise RuntimeError(f"SITL i2c: {' '.join(ans)}")
        return int(ans[1])

    def i2c_read(self, addr: int, reg: int, n: int) -> tuple[int, bytes]:
        """(result, bytes) of a write of reg then a repeated-start read of n bytes (n <= 32)."""
        ans = self.control(f"i2c r {addr:02x} {reg:02x} {n}").split()
        if len(ans) < 2 or ans[0] != "I2C":
            raise RuntimeError(f"SITL i2c: {' '.join(ans)}")
        return int(ans[1]), bytes(int(b, 16) for b in ans[2:])

    def imu_data(self) -> tuple[int, ...] | None:
        """The seven data registers (AX, AY, AZ, TEMP, GX, GY, GZ) of one 14-byte burst from 0x3B, or None
        when the transfer failed."""
        r, b = self.i2c_read(0x68, 0x3B, 14)
        if r != 0:
            return None
        return tuple(int.from_bytes(b[2 * k:2 * k + 2], "big", signed=True) for k in range(7))

    def adc(self) -> tuple[int, list[int]]:
        """(result, the eight counts) of the application's ADC port."""
        ans = self.control("adc").split()
        if len(ans) < 2 or ans[0] != "ADC":
            raise RuntimeError(f"SITL adc: {' '.join(ans)}")
        return int(ans[1]), [int(v) for v in ans[2:]]

    def fault(self, what: str) -> str:
        """A sensor fault control line: `imu absent|nack|stuck|saturate|ok` or `sole C stuck|open|short|ok`."""
        ans = self.control(what)
        if not ans.endswith(" ok"):
            raise RuntimeError(f"SITL refused {what!r}: {ans}")
        return ans

    def bus(self, reset: bool = False) -> dict:
        """The servo bus's figures since boot (or since the last reset): ticks, mean/max/last bus time per
        tick (us), status and position READs per tick, the return delay state and the EEPROM writes."""
        ans = self.control("bus").split()
        kv = dict(w.split(":", 1) for w in ans[1:])
        out = {k: (v if k == "rd" else int(v)) for k, v in kv.items()}
        out["status_reads"] /= 100.0
        out["pos_reads"] /= 100.0
        if reset:
            self.control("bus-reset")
        return out

    def truth(self) -> dict | None:
        """The physics' last truth block (physics mode), or None."""
        ans = self.control("truth").split()
        if len(ans) < 2 or ans[1] == "none":
            return None
        kv = dict(w.split(":", 1) for w in ans[1:])
        return {k: (int(v) if "," not in v else tuple(int(x) for x in v.split(","))) for k, v in kv.items()}

    def stop(self) -> None:
        if self._client:
            self._client.close()
            self._client = None
        if self.port:
            self.port.close()
            self.port = None
        if self.proc:
            if self.proc.poll() is None:
                try:
                    self.proc.stdin.write("quit\n")
                    self.proc.stdin.flush()
                    self.proc.wait(timeout=2)
                except (BrokenPipeError, subprocess.TimeoutExpired, OSError):
                    self.proc.kill()
                    self.proc.wait()
            self.proc = None

    def __enter__(self) -> "Sitl":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


# ---------------------------------------------------------------- scripted runs (--script)
def script_line(t_us: int, name: str, seq: int, **values) -> str:
    """One `--script` line: host link message `name` reaching the firmware at simulated t_us."""
    from marcha.device.codec import encode_frame, pack
    from marcha.device.protocol import PROTOCOL
    frame = encode_frame(PROTOCOL.by_name[name].id, seq, pack(name, **values))
    return f"{int(t_us)} {frame.hex()}"


def walk_script(steps: int = 2, start_us: int = 1_500_000, stand_after_us: int = 2_000_000,
                quit_us: int | None = None, gait_c: list[int] | None = None, params=None) -> str:
    """A scripted walk: HELLO, the parameters (params: a marcha.gait.paramfile.ParamFile; default the
    defaults) with gait.k = steps and no link supervision, TORQUE on, PLAN, START at start_us, quit
    after the walk's duration + stand_after_us (or at quit_us). The same script gives the same
    firmware output bit for bit with --clock model."""
    from marcha.device.protocol import PROTOCOL
    from marcha.gait.paramfile import GROUP_ORDER, defaults_param_file, field_names
    wire = (params or defaults_param_file()).wire_values()
    gait = list(gait_c) if gait_c is not None else wire["gait"]
    names = field_names("gait")
    gait[names.index("k")] = steps
    app = wire["app"]
    app[field_names("app").index("link_timeout_ms")] = 0
    lines = [script_line(20_000, "HELLO", 1, protocol_version=PROTOCOL.version)]
    seq = 2
    for i, g in enumerate(GROUP_ORDER):
        vals = {"gait": gait, "ga": wire["ga"], "app": app}[g]
        lines.append(script_line(30_000 + 10_000 * i, "SET_PARAMS", seq, group=i, count=len(vals), values=vals))
        seq += 1
    lines.append(script_line(100_000, "TORQUE", seq, on=1))
    lines.append(script_line(200_000, "PLAN", seq + 1))
    lines.append(script_line(start_us, "START", seq + 2))
    if quit_us is None:
        t_us = gait[names.index("T")]
        quit_us = start_us + (steps + 2) * t_us + stand_after_us   # start/stop phases ~ one step each
    lines.append(f"{int(quit_us)} quit")
    return "\n".join(lines) + "\n"


def run_script(script: str, physics: bool | str | None = None, speed: float = 0.0, clock: str = "model",
               eeprom: Path | None = None, timeout: float = 300.0, binary: Path | None = None,
               clock_start: int | None = None) -> bytes:
    """Run the SITL on a `--script` (a fresh EEPROM unless given) and return its host link output.
    clock_start: the simulated clock's first value (the script's times count from it)."""
    import tempfile
    binary = Path(binary) if binary else build()
    with tempfile.TemporaryDirectory() as d:
        sp = Path(d) / "input.script"
        sp.write_text(script, encoding="ascii")
        args = [str(binary), "--script", str(sp), "--eeprom", str(eeprom or Path(d) / "eeprom.bin"),
                "--speed", str(speed), "--clock", clock]
        if physics:
            args += ["--physics", PHYSICS_CMD if physics is True else physics]
        if clock_start is not None:
            args += ["--clock-start", str(int(clock_start))]
        r = subprocess.run(args, capture_output=True, timeout=timeout)
    if r.returncode != 0:
        raise RuntimeError(f"the SITL exited with code {r.returncode}: {r.stderr.decode(errors='replace').strip()}")
    return r.stdout


def decode_output(data: bytes) -> list[tuple[str, dict]]:
    """The messages of a SITL's host link output, in order (a bad frame raises)."""
    from marcha.device.codec import FrameDecoder, ProtocolError, unpack
    out = []
    for f in FrameDecoder().feed(data):
        if isinstance(f, ProtocolError):
            raise f
        out.append(unpack(f.type, f.payload))
    return out


def walk(speed: float = 20.0, eeprom: Path | None = None, echo=print) -> dict:
    """A short walk in SITL end to end: handshake, torque, plan, start, wait, summary."""
    from marcha.device.protocol import PROTOCOL
    st_ = PROTOCOL.state
    eeprom = eeprom or REPO / "build" / "native" / "sitl_walk_eeprom.bin"
    with Sitl(eeprom=eeprom, speed=speed) as s:
        c = s.client()
        hello = c.hello()
        echo(f"SITL on {s.path}: protocol {hello['protocol_version']}, {hello['tick_hz']} Hz tick, "
             f"parameter store: {PROTOCOL.store_status_name(hello['store_status'])}")
        gait = c.get_params(0)
        app = list(c.get_params(2))
        app[0] = 0                            # link_timeout_ms 0: no link supervision (this helper polls slowly)
        app[1] = 500                          # stop_ramp_ms
        c.set_params(2, app)
        c.command("TORQUE", on=1)
        c.command("PLAN")
        c.wait_for(lambda st: st["state"] == st_["READY"], timeout=30)
        c.command("START")
        st = c.wait_for(lambda st: st["state"] in (st_["IDLE"], st_["FAULT"], st_["ESTOP"], st_["FALLEN"]), timeout=120,
                        poll=0.1)
        time.sleep(0.1)
        records = list(c.logs)
        from marcha.device import logs, log_report
        from marcha.device import log_zmp
        end = "walk done" if any(PROTOCOL.event_name(e["code"]) == "WALK_DONE" for e in c.events) else None
        wl = logs.from_records(records, {"tick_hz": str(hello["tick_hz"]), "gait_c_values": " ".join(map(str, gait))},
                               end)
        s_ = log_report.summary(wl, log_zmp.polygons_for_log(wl)) if records else {}
        summary = {"state": PROTOCOL.state_name(st["state"]), "steps": gait[2], "records": len(records),
                   "records_produced": st["log_seq"], "records_dropped": st["log_dropped"],
                   "plans_late": st["plans_late"], "ticks": st["ticks"], "sim_time_s": st["time_us"] / 1e6,
                   "played_body": s_.get("played_body", "none"),
                   "zmp_err_played_mm": s_.get("played_mean_mm", float("nan")),
                   "zmp_err_played_max_mm": s_.get("played_max_mm", float("nan")),
                   "played_inside_pct": 100.0 * s_.get("played_inside", float("nan")),
                   "played_margin_min_mm": s_.get("played_margin_min_mm", float("nan")),
                   "zmp_err_point_mass_mm": s_.get("pm_mean_mm", float("nan")),
                   "zmp_err_point_mass_max_mm": s_.get("pm_max_mm", float("nan")),
                   "point_mass_inside_pct": 100.0 * s_.get("pm_inside", float("nan")),
                   "point_mass_margin_min_mm": s_.get("pm_margin_min_mm", float("nan")),
                   "zmp_err_before_mm": s_.get("err_before_mean_mm", float("nan")),
                   "zmp_err_after_mm": s_.get("err_after_mean_mm", float("nan")),
                   "events": [PROTOCOL.event_name(e["code"]) for e in c.events]}
        echo(f"walk: {summary['steps']} steps, final state {summary['state']}, {summary['records']} LOG records, "
             f"{summary['plans_late']} late plans, {summary['ticks']} servo ticks, "
             f"{summary['sim_time_s']:.2f} s simulated")
        echo(f"played ZMP error vs reference (the servo goals at the ticks, {summary['played_body']}: the logged "
             f"joint angles at the hip the logged CoM gives): mean {summary['zmp_err_played_mm']:.2f} mm, "
             f"max {summary['zmp_err_played_max_mm']:.2f} mm; inside the support polygon "
             f"{summary['played_inside_pct']:.1f} % of the ticks, smallest margin {summary['played_margin_min_mm']:.2f} mm")
        echo(f"played ZMP, point mass at the logged CoM: mean {summary['zmp_err_point_mass_mm']:.2f} mm, "
             f"max {summary['zmp_err_point_mass_max_mm']:.2f} mm; inside {summary['point_mass_inside_pct']:.1f} %, "
             f"smallest margin {summary['point_mass_margin_min_mm']:.2f} mm")
        echo(f"ZMP error vs reference (mean), {log_zmp.PLANNED_LABEL}: {summary['zmp_err_before_mm']:.2f} mm "
             f"before optimization, {summary['zmp_err_after_mm']:.2f} mm after")
        echo(f"events: {', '.join(summary['events'])}")
        return summary


if __name__ == "__main__":
    import sys
    if sys.argv[1:2] != ["walk"]:
        print("usage: python -m marcha.device.sitl walk", file=sys.stderr)
        sys.exit(2)
    walk()
