"""Host commands over the link against a scripted fake firmware on a pty.

The fake (FakeFirmware below) speaks marcha.device.codec's frames and exists only for the host-side
paths that need exact control: a link that drops after record N, a device that never answers,
a NACK on a chosen request. The happy paths and the firmware's own NACKs are tested against the
real SITL firmware in test_cli_sitl.py.
"""
from __future__ import annotations

import os
import select
import threading
import time
import tty

from marcha.device import codec
from marcha.device.protocol import PROTOCOL
from marcha.gait import params as P

PR = PROTOCOL
ST = PR.state


class FakeFirmware:
    def __init__(self, drop_after: int | None = None, silent: bool = False, nack: dict | None = None,
                 record_period_s: float = 0.002, ignore: tuple[str, ...] = (), drop_at_source=()):
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        self.name = os.ttyname(self.slave)    # the host opens it by name; we keep our slave fd open
        self.drop_after, self.silent, self.nack = drop_after, silent, nack or {}
        self.period = record_period_s
        self.ignore = ignore
        self.drop_at_source = set(drop_at_source)   # record numbers produced but not sent (a full link)
        self.dropped = 0
        self.groups = {0: [s.to_c(s.default) for s in P.SPECS["gait"]],
                       1: [s.to_c(s.default) for s in P.SPECS["ga"]],
                       2: [a["default"] for a in PR.app_params]}
        self.staged: dict[int, list[int]] = {}
        self.state, self.torque, self.sent = ST["IDLE"], 0, 0
        self.received: list[str] = []
        self.frames: list[tuple[str, int]] = []      # (message, seq) in arrival order
        self._alive = True
        self._walk: threading.Thread | None = None
        self._wlock = threading.Lock()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    # -- wire
    def _send(self, name: str, seq: int = 0, **fields):
        if not self._alive:
            return
        with self._wlock:
            try:
                os.write(self.master, codec.encode_frame(PR.by_name[name].id, seq, codec.pack(name, **fields)))
            except OSError:
                pass

    def close(self):
        if self._alive:
            self._alive = False
            time.sleep(0.02)
            for fd in (self.master, self.slave):
                try:
                    os.close(fd)
                except OSError:
                    pass

    def _run(self):
        dec = codec.FrameDecoder()
        while self._alive:
            try:
                r, _, _ = select.select([self.master], [], [], 0.02)
                data = os.read(self.master, 4096) if r else b""
            except OSError:
                return
            for fr in dec.feed(data):
                if isinstance(fr, codec.ProtocolError):
                    continue
                name, f = codec.unpack(fr.type, fr.payload)
                self.received.append(name)
                self.frames.append((name, fr.seq))
                if not self.silent and name not in self.ignore:
                    self._handle(name, fr.seq, f)

    def _handle(self, name, seq, f):
        if name in self.nack:
            reason, field, value, lo, hi = self.nack[name]
            self._send("NACK", seq, ref_type=PR.by_name[name].id, ref_seq=seq, reason=PR.nack[reason],
                       field=field, value=value, min=lo, max=hi)
            return
        ack = dict(ref_type=PR.by_name[name].id, ref_seq=seq)
        if name == "HELLO":
            self._send("HELLO_REPLY", seq, protocol_version=PR.version, firmware_version=0x000901,
                       max_payload=PR.max_payload, n_gait=len(self.groups[0]), n_ga=len(self.groups[1]),
                       n_app=len(self.groups[2]), tick_hz=100, store_status=0, cycles_hz=72_000_000,
                       cycles_source=PR.cycles_source["CPU"])
        elif name == "GET_PARAMS":
            v = self.groups[f["group"]]
            self._send("PARAMS", seq, group=f["group"], count=len(v), values=v)
        elif name == "SET_PARAMS":
            self.groups[f["group"]] = list(f["values"])
            self._send("ACK", seq, **ack)
        elif name == "STAGE_PARAMS":
            self.staged[f["group"]] = list(f["values"])
            self._send("ACK", seq, **ack)
        elif name == "COMMIT_PARAMS":
            self.groups.update(self.staged)
            self.staged = {}
            self._send("ACK", seq, **ack)
        elif name == "GET_STATUS":
            self._send("STATUS", seq, time_us=0, state=self.state, torque=self.torque, step=0, steps_planned=0,
                       plans_late=0, ticks=0, tick_late_max_us=0, fault_id=0, fault_code=0, store_status=0,
                       rx_errors=0, log_seq=self.sent, log_dropped=self.dropped)
        elif name == "GET_SERVOS":
            self._send("SERVOS", seq, id=[9, 11, 13, 15, 17, 10, 12, 14, 16, 18], position=[512] * 10,
                       goal=[65535] * 10, voltage_dv=[120] * 10, temperature_c=[40] * 10, error=[0] * 10,
                       result=[0] * 10)
        elif name == "PLAN":
            self.state = ST["READY"]
            self._send("ACK", seq, **ack)
        elif name == "START":
            self.state = ST["WALKING"]
            self._send("ACK", seq, **ack)
            self._walk = threading.Thread(target=self._stream, daemon=True)
            self._walk.start()
        elif name in ("STOP", "ESTOP", "CLEAR"):
            self.state = {"STOP": ST["IDLE"], "ESTOP": ST["ESTOP"], "CLEAR": ST["IDLE"]}[name]
            self._send("ACK", seq, **ack)
        elif name == "TORQUE":
            self.torque = f["on"]
            self._send("ACK", seq, **ack)
        else:
            self._send("ACK", seq, **ack)

    def _stream(self):
        from marcha.cli.walk import played_instants
        names = [s.name for s in P.SPECS["gait"]]
        g = self.groups[0]
        n_total = played_instants(g)
        n_step = g[names.index("samples_per_step")]
        for i in range(n_total):
            if self.state != ST["WALKING"] or not self._alive:
                return
            if self.drop_after is not None and i == self.drop_after:
                time.sleep(0.3)           # let the host read what was sent (a hang-up discards unread bytes)
                self.close()
                return
            self.sent += 1                # produced: numbered at the source, sent or dropped
            if i in self.drop_at_source:
                self.dropped += 1
                time.sleep(self.period)
                continue
            self._send("LOG", 0, index=i, time_us=10_000 * i, step=i // n_step, instant=i % n_step, flags=1,
                       zmp_ref_x_um=100 * i, zmp_ref_y_um=0, zmp_before_x_um=100 * i + 5000, zmp_before_y_um=0,
                       zmp_after_x_um=100 * i + 500, zmp_after_y_um=0, com_x_um=0, com_y_um=0, com_z_um=170000,
                       fitness=500, generations=3, cycles=1000 + i, servo_errors=0)
            time.sleep(self.period)
        self.state = ST["IDLE"]
        self._send("EVENT", 0, code=PR.event["WALK_DONE"], detail=0, value=n_total // n_step, time_us=0)


import csv as _csv

import pytest
from click.testing import CliRunner

from marcha.cli import main
from marcha.device.logs import read_log


@pytest.fixture
def fake():
    devs = []

    def make(**kw):
        d = FakeFirmware(**kw)
        devs.append(d)
        return d
    yield make
    for d in devs:
        d.close()


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_walk_streams_every_record_to_csv(fake, tmp_path):
    d = fake()
    log = tmp_path / "walk.csv"
    r = run("walk", "--port", d.name, "--steps", 2, "--log", log)
    assert r.exit_code == 0, r.output
    from marcha.cli.walk import played_instants
    n = played_instants(d.groups[0])
    n_step = P.GaitParams().samples_per_step
    assert n == 3 * n_step                              # k = 2: (k + 1) windows of one step's samples
    wl = read_log(log)
    assert len(wl) == n and wl.columns["index"].tolist() == list(range(n)) and wl.notes == []
    assert wl.end.startswith(f"walk done: {n} records")
    assert f"({n} of {n} records)" in r.output
    assert "ZMP error before optimization: mean 5.00 mm" in r.output
    assert d.received[:1] == ["HELLO"] and "PLAN" in d.received and "START" in d.received
    assert d.groups[0][[s.name for s in P.SPECS["gait"]].index("k")] == 2      # --steps set gait.k


def test_dropped_link_keeps_every_record_and_says_where(fake, tmp_path):
    d = fake(drop_after=37)
    log = tmp_path / "cut.csv"
    r = run("walk", "--port", d.name, "--steps", 2, "--log", log)
    assert r.exit_code == 7, r.output
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("Error: link lost after record 36 (step 0, instant 36")
    wl = read_log(log)                                   # complete and parseable
    assert len(wl) == 37 and wl.columns["index"].tolist() == list(range(37))
    assert wl.end.startswith("link lost after record 36")
    rows = list(_csv.reader(l for l in log.read_text().splitlines() if not l.startswith("#")))
    assert all(len(row) == len(rows[0]) for row in rows)


def test_records_dropped_at_the_source_are_counted_and_the_walk_fails(fake, tmp_path):
    n = 3 * P.GaitParams().samples_per_step                      # k = 2: 3 windows of one step's samples
    lost = set(range(50, 60)) | {n - 3, n - 2, n - 1}              # a gap, and the last three (seen only in STATUS)
    d = fake(drop_at_source=lost)
    log = tmp_path / "lossy.csv"
    r = run("walk", "--port", d.name, "--steps", 2, "--log", log)
    assert r.exit_code == 8, r.output
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and err[0] == (f"Error: walk done: {n - 13} records, 0 plan(s) late; 13 of {n} "
                                        "LOG records lost (13 dropped by the device: its host link was full)")
    assert f"LOG records LOST: 13 of {n} produced (13 dropped by the device: its host link was full)" in r.output
    assert f"({n - 13} of {n} records, 13 lost)" in r.output
    wl = read_log(log)
    assert len(wl) == n - 13 and sorted(set(range(n)) - set(wl.columns["index"].tolist())) == sorted(lost)
    assert (wl.meta["records_received"], wl.meta["records_produced"], wl.meta["records_lost"],
            wl.meta["records_dropped"]) == (str(n - 13), str(n), "13", "13")
    assert wl.records() == {"received": n - 13, "produced": n, "lost": 13, "dropped": 13, "produced_known": True}
    assert wl.notes == ["1 gap(s) in the record index (10 record(s) missing between them)"]
    text = log.read_text().splitlines()
    assert text[-1].startswith("# end: walk done") and text[-5] == f"# records_received: {n - 13}"


def test_no_handshake_from_a_silent_device(fake):
    d = fake(silent=True)
    r = run("info", "--port", d.name, "--timeout", 0.3)
    assert r.exit_code == 4
    assert r.stderr.strip() == f"Error: no handshake on {d.name}: no HELLO reply within 0.3 s (is it running the marcha firmware?)"


def test_nack_names_the_field_value_and_range(fake, tmp_path):
    d = fake(nack={"STAGE_PARAMS": ("PARAM", 0, 500000, 0, 120000)})
    r = run("upload", _default(), "--port", d.name)
    assert r.exit_code == 5, r.output
    assert r.stderr.strip() == ("Error: upload [gait]: NACK PARAM: the firmware rejected gait.Lp = 500 mm "
                                "(allowed 0..120 mm); nothing changed (no group was applied)")
    assert "COMMIT_PARAMS" not in d.received
    i_seed = [s.name for s in P.SPECS["ga"]].index("seed")      # a uint32 bit pattern is shown unsigned
    d = fake(nack={"STAGE_PARAMS": ("PARAM", i_seed, -1, 0, -1)})
    r = run("upload", _default(), "--port", d.name)
    assert r.exit_code == 5 and "the firmware rejected gait.#" not in r.stderr


def _default():
    from pathlib import Path
    return Path(__file__).resolve().parents[1] / "examples" / "default.toml"


def test_upload_verifies_read_back_and_bad_file_sends_nothing(fake, tmp_path):
    d = fake()
    p = tmp_path / "p.toml"
    p.write_text("[gait]\nLp = 50.0\n[ga]\npop = 16\n")
    r = run("upload", p, "--port", d.name)
    assert r.exit_code == 0, r.output
    assert f"[gait] {len(P.SPECS['gait'])} values uploaded and verified" in r.output
    assert d.groups[0][0] == 50000 and d.groups[1][0] == 16
    bad = tmp_path / "bad.toml"
    bad.write_text("[gait]\nLp = 500.0\n")
    before = list(d.received)
    r = run("upload", bad, "--port", d.name)
    assert r.exit_code == 1 and "gait.Lp = 500 mm is not allowed: allowed range 0..120 mm" in r.stderr
    assert d.received == before                       # nothing sent, not even HELLO


def test_port_that_does_not_exist():
    r = run("info", "--port", "/dev/ttyMARCHA-none")
    assert r.exit_code == 3 and r.stderr.startswith("Error: cannot open port /dev/ttyMARCHA-none")
    r = run("info")
    assert r.exit_code == 3 and "no port" in r.stderr


def test_simple_commands(fake):
    d = fake()
    r = run("torque", "on", "--port", d.name)
    assert r.exit_code == 0 and d.torque == 1 and "torque on" in r.output
    r = run("estop", "--port", d.name)
    assert r.exit_code == 0 and "state ESTOP" in r.output
    r = run("stop", "--port", d.name)
    assert r.exit_code == 0 and "state IDLE" in r.output
    assert d.received[-3:] == ["STOP", "HELLO", "GET_STATUS"]       # STOP first, no handshake needed
    r = run("info", "--port", d.name)
    assert r.exit_code == 0, r.output
    assert f"marcha firmware 0.9.1, protocol {PR.version}" in r.output and "[gait]" in r.output and "Lp" in r.output


def test_ctrl_c_sends_stop_and_keeps_the_log(fake, tmp_path):
    import signal
    import subprocess
    import sys
    d = fake(record_period_s=0.01)
    log = tmp_path / "int.csv"
    # a shell that starts jobs in the background (nohup ... &, CI runners) hands its children SIGINT
    # ignored, and Python then installs no KeyboardInterrupt handler: give the walk the terminal's default
    p = subprocess.Popen([sys.executable, "-m", "marcha.cli", "walk", "--port", d.name, "--steps", "4",
                          "--log", str(log)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 20
    while d.sent < 20 and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.01)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=20)
    assert p.returncode == 130, err
    assert "STOP" in d.received and d.state == ST["IDLE"]
    wl = read_log(log)
    assert 20 <= len(wl) < 200 and wl.columns["index"].tolist() == list(range(len(wl)))
    assert wl.end.startswith("interrupted after record ") and wl.end.endswith("STOP sent")
    assert err.strip().splitlines()[-1].startswith("Error: interrupted after record")


def test_demo_chain_on_a_port_leaves_log_plots_and_summary(fake, tmp_path):
    d = fake()
    out = tmp_path / "demo"
    r = run("demo", "--port", d.name, "--out", out, "--steps", 2)
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in (out / "plots").iterdir()) == [
        "cycles.png", "fitness_generations.png", "zmp_error.png", "zmp_floor.png"]
    assert len(read_log(out / "walk_log.csv")) == 3 * P.GaitParams().samples_per_step
    assert (out / "params.toml").exists()
    assert "summary:" in r.output and "ZMP error after optimization:  mean 0.50 mm" in r.output


def test_request_timeout_after_the_handshake(fake):
    """No reply: the same frame again (same seq) every 0.25 s until --timeout, then one line."""
    d = fake(ignore=("TORQUE",))
    r = run("torque", "on", "--port", d.name, "--timeout", 0.6)
    assert r.exit_code == 6
    assert r.stderr.strip() == "Error: torque on: no reply from the device within 0.6 s"
    torques = [seq for name, seq in d.frames if name == "TORQUE"]
    assert len(torques) == 3 and len(set(torques)) == 1, d.frames     # sent, then asked for again twice
    assert d.received[0] == "HELLO" and set(d.received) <= {"HELLO", "TORQUE", "KEEPALIVE"}
