"""No silent record loss, and the unit of LOG.cycles from the device, end to end on the SITL.

- LOG records are numbered at the source: a host link too slow for the LOG stream (the SITL's
  --link-baud / --tx-ring) drops records, and `marcha walk` says how many and exits 8.
- At --speed 0 the SITL's clock waits for the host (flow control): a host that stops reading for a
  while, or polls slowly in real time, loses nothing and times nothing out.
- HELLO_REPLY says what LOG.cycles counts; `marcha walk` / `plot` / `demo` on a SITL's pty take the
  budget and the unit from it (host ns for --clock host, simulated 72 MHz cycles for --clock model).
"""
import time

import pytest
from click.testing import CliRunner

from marcha.cli import main
from marcha.cli.common import EXIT_LINK_LOST, EXIT_RECORDS_LOST, CliError
from marcha.device.codec import FrameDecoder, encode_frame, pack, unpack
from marcha.device.protocol import PROTOCOL
from marcha.device.logs import read_log
from marcha.gait import params as P

APP_REST = [a["default"] for a in PROTOCOL.app_params[8:]]   # the sensors' app fields at their defaults

S = PROTOCOL.state
N = P.GaitParams().samples_per_step   # a walk of k steps logs (k + 1) N records
GAIT_NAMES = [s.name for s in P.SPECS["gait"]]




def run(*args, env=None):
    return CliRunner(env=env).invoke(main, [str(a) for a in args])


# ---------------------------------------------------------------- records lost at the source
def test_a_host_link_slower_than_the_log_stream_loses_records_and_the_walk_says_how_many(sitl, tmp_path):
    # 57600 baud carries 5760 B/s; the LOG stream alone is 100 records/s of LOG_WIRE bytes
    log_wire = len(encode_frame(PROTOCOL.by_name["LOG"].id, 0, pack("LOG", check=False)))
    assert 100 * log_wire > 5760
    s = sitl(speed=5.0, link_baud=57600, tx_ring=2048)
    log = tmp_path / "lossy.csv"
    r = run("walk", "--port", s.path, "--steps", 2, "--log", log)
    assert r.exit_code == EXIT_RECORDS_LOST, r.output
    wl = read_log(log)
    produced, lost = int(wl.meta["records_produced"]), int(wl.meta["records_lost"])
    assert produced == 3 * N                                   # every played instant was numbered
    assert 0 < lost < produced and len(wl) + lost == produced
    assert int(wl.meta["records_dropped"]) == lost              # all of them dropped by the device, counted
    missing = sorted(set(range(produced)) - set(wl.columns["index"].tolist()))
    assert len(missing) == lost and wl.end.startswith("walk done")
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].endswith(
        f"; {lost} of {produced} LOG records lost ({lost} dropped by the device: its host link was full)")
    assert f"LOG records LOST: {lost} of {produced} produced" in r.output


# ---------------------------------------------------------------- --speed 0: flow control
class RawHost:
    """A host on the SITL's pty that decides itself when it reads (no reader thread)."""

    def __init__(self, port):
        self.port, self.seq, self.dec, self.msgs = port, 0, FrameDecoder(), []

    def send(self, name, **values):
        self.seq = (self.seq + 1) & 0xFF
        self.port.write(encode_frame(PROTOCOL.by_name[name].id, self.seq, pack(name, **values)))
        self.port.flush()

    def read(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            data = self.port.read(self.port.in_waiting or 1)
            for f in self.dec.feed(data):
                assert not isinstance(f, Exception), f
                self.msgs.append(unpack(f.type, f.payload))

    def request(self, name, reply, timeout=5.0, **values):
        self.send(name, **values)
        n0, end = len(self.msgs), time.monotonic() + timeout
        while time.monotonic() < end:
            self.read(0.01)
            for m in self.msgs[n0:]:
                if m[0] in (reply, "NACK"):
                    assert m[0] == reply, m
                    return m[1]
        raise AssertionError(f"no {reply} to {name}")


def test_speed_0_waits_for_a_host_that_stops_reading_and_loses_nothing(sitl):
    s = sitl(speed=0)
    h = RawHost(s.port)
    h.request("HELLO", "HELLO_REPLY", protocol_version=PROTOCOL.version)
    gait = h.request("GET_PARAMS", "PARAMS", group=0)["values"]
    gait[GAIT_NAMES.index("k")] = 30                           # 31 windows: far more than the SITL's buffers hold
    h.request("SET_PARAMS", "ACK", group=0, count=len(gait), values=gait)
    h.request("SET_PARAMS", "ACK", group=2, count=len(APP_REST) + 8, values=[1000, 300, 1, 1, 32, 32, 0, 0] + APP_REST)   # link supervision on, 1 s
    h.request("TORQUE", "ACK", on=1)
    h.request("PLAN", "ACK")
    deadline = time.monotonic() + 20
    while (st := h.request("GET_STATUS", "STATUS"))["state"] != S["READY"]:
        assert st["state"] == S["PLANNING"] and time.monotonic() < deadline, st
        time.sleep(0.02)
    h.request("START", "ACK")
    for _ in range(30):                                        # 1.5 s: alive (STATUS polls) but not reading
        h.send("GET_STATUS")
        time.sleep(0.05)
    st = h.request("GET_STATUS", "STATUS", timeout=20)
    deadline = time.monotonic() + 60
    while (st["state"] == S["WALKING"] or st["state"] == S["STOPPING"]) and time.monotonic() < deadline:
        time.sleep(0.02)
        st = h.request("GET_STATUS", "STATUS")
    h.read(0.1)
    logs = [m[1] for m in h.msgs if m[0] == "LOG"]
    events = [PROTOCOL.event_name(m[1]["code"]) for m in h.msgs if m[0] == "EVENT"]
    assert st["state"] == S["IDLE"] and "WALK_DONE" in events, events
    assert "LINK_LOST" not in events and "SERVO_FAULT" not in events
    assert st["log_dropped"] == 0 and st["log_seq"] == 31 * N
    assert [l["index"] for l in logs] == list(range(31 * N))


def test_port_sitl_at_speed_0_walks_without_link_timeouts_or_lost_records(tmp_path):
    env = {"MARCHA_SITL_SPEED": "0", "MARCHA_SITL_EEPROM": str(tmp_path / "ee.bin")}
    log = tmp_path / "w.csv"
    r = run("walk", "--port", "sitl", "--steps", 8, "--log", log, env=env)     # default link timeout 1 s
    assert r.exit_code == 0, r.output
    wl = read_log(log)
    assert len(wl) == 9 * N and wl.columns["index"].tolist() == list(range(9 * N))
    assert wl.meta["records_lost"] == "0" and wl.meta["records_dropped"] == "0"
    assert not any("LINK_LOST" in n or "SERVO_FAULT" in n for n in log.read_text().splitlines() if n.startswith("#"))


def test_a_plan_the_device_gave_up_says_why(sitl):
    from marcha.cli.session import session
    from marcha.cli.walk import _wait_state
    s = sitl(speed=0)
    with session(s.path) as sess:
        sess.request("SET_PARAMS", group=2, count=len(APP_REST) + 8, values=[100, 300, 1, 1, 32, 32, 0, 0] + APP_REST)   # link timeout 100 ms
        sess.request("TORQUE", on=1)
        ev0 = len(sess.client.events)
        sess.request("PLAN")
        time.sleep(0.6)                   # the host falls silent: the SITL waits 100 ms of real time for it, then runs on
        with pytest.raises(CliError) as e:
            _wait_state(sess, {S["READY"]}, {S["IDLE"], S["ESTOP"], S["FAULT"]}, 3.0, "plan", events_from=ev0)
    assert e.value.exit_code == EXIT_LINK_LOST
    assert e.value.message == ("plan: device went to state IDLE: the firmware lost the host link (no frame "
                               "within 100 ms) and stopped planning")


# ---------------------------------------------------------------- the unit of LOG.cycles
def test_walk_plot_and_demo_on_a_host_clock_sitl_pty_count_host_ns(sitl, tmp_path):
    s = sitl(speed=5.0, clock="host")                          # as `marcha sitl`, then --port /dev/pts/N
    log = tmp_path / "w.csv"
    r = run("walk", "--port", s.path, "--steps", 2, "--log", log)
    assert r.exit_code == 0, r.output
    wl = read_log(log)
    assert (wl.meta["cycles_hz"], wl.meta["cycles_source"]) == ("1000000000", "HOST_NS")
    assert wl.meta["cycles_unit"] == "host ns (SITL --clock host)"
    budget = (1_000_000 // N) * 1000                           # one instant of T = 1 s, in host ns
    assert wl.meta["budget_cycles"] == str(budget)
    line = f"of the {budget * N} host ns (SITL --clock host) a step has"   # the window's budget: N instants
    assert line in r.output
    r = run("plot", log, "--out", tmp_path / "plots")
    assert r.exit_code == 0 and line in r.output and (tmp_path / "plots" / "cycles.png").exists()
    r = run("demo", "--port", s.path, "--steps", 2, "--out", tmp_path / "demo")
    assert r.exit_code == 0, r.output
    assert line in r.output
    assert read_log(tmp_path / "demo" / "walk_log.csv").meta["cycles_source"] == "HOST_NS"


def test_a_model_clock_sitl_pty_counts_simulated_72_mhz_cycles(sitl, tmp_path):
    s = sitl(speed=2.0, clock="model")
    r = run("info", "--port", s.path)
    assert r.exit_code == 0 and ("LOG.cycles count simulated CPU cycles (72 MHz, SITL --clock model): "
                                 "72000000 per second") in r.output
    log = tmp_path / "w.csv"
    r = run("walk", "--port", s.path, "--steps", 2, "--log", log)
    assert r.exit_code == 0, r.output
    wl = read_log(log)
    assert (wl.meta["cycles_hz"], wl.meta["cycles_source"]) == ("72000000", "SIMULATED")
    assert wl.meta["budget_cycles"] == str((1_000_000 // N) * 72)
