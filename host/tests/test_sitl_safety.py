"""Safety under faults, end to end on the SITL firmware (issue 15): link liveness against a junk
sender, the e-stop input, ESTOP from a second process and from the walk's key, atomic uploads,
uint32 seeds, a mid-session HELLO. Each test starts its own SITL with a fresh EEPROM file."""
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from marcha.cli import main
from marcha.device.codec import encode_frame
from marcha.device.link import Nack
from marcha.device.protocol import PROTOCOL
from marcha.gait import params as P
from test_sitl import connect

S, E, N = PROTOCOL.state, PROTOCOL.event, PROTOCOL.nack
GAIT, GA, APP = 0, 1, 2


SITL_SPEED = 2.0      # the sitl fixture's default (conftest.py)


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def walking(s, k=20, link_timeout_ms=1000):
    c = connect(s, k=k, link_timeout_ms=link_timeout_ms)   # test_sitl's session set-up
    c.command("PLAN")
    c.wait_for(lambda st: st["state"] == S["READY"], timeout=30, poll=0.02)
    c.command("START")
    c.wait_for(lambda st: st["state"] == S["WALKING"], timeout=5, poll=0.02)
    return c


def event_of(c, code, detail=None):
    return next((e for e in c.events if e["code"] == code and (detail is None or e["detail"] == detail)), None)


def test_dead_host_and_a_junk_sender_stop_at_the_link_timeout(sitl):
    s = sitl(speed=1.0)
    c = walking(s)
    last_good = c.status()["time_us"]              # the dead host's last frame
    junk = [encode_frame(0x55, 1, b"\x07"),          # unknown type, valid CRC
            encode_frame(PROTOCOL.by_name["GET_STATUS"].id, 2, b"\x07"),   # GET_STATUS of the wrong size
            encode_frame(PROTOCOL.by_name["STATUS"].id, 3, b""),           # a device-to-host type
            encode_frame(PROTOCOL.by_name["TORQUE"].id, 4, b"\x07")]       # a field out of range
    t_end = time.monotonic() + 3.0
    k = 0
    while time.monotonic() < t_end and event_of(c, E["LINK_LOST"]) is None:
        c.send_raw(junk[k % len(junk)])           # 10 Hz
        k += 1
        time.sleep(0.1)
    lost = event_of(c, E["LINK_LOST"])
    assert lost is not None, f"still walking after {k} junk frames"
    after_ms = (lost["time_us"] - last_good) / 1000
    assert 1000 <= after_ms <= 1020, after_ms     # the 1000 ms timeout, to the tick
    st = c.wait_for(lambda st: st["state"] == S["IDLE"], timeout=5)
    assert st["rx_errors"] >= 9                    # every junk frame counted
    assert {e.reason for e in c.rx_errors} <= set()  # the device never sent a bad frame


def test_mid_session_hello_of_another_version_keeps_the_session_and_stop_works(sitl):
    s = sitl()
    c = walking(s, link_timeout_ms=0)
    with pytest.raises(Nack) as e:
        c.request("HELLO", protocol_version=1)
    assert e.value.reason == N["VERSION"]
    assert c.status()["state"] == S["WALKING"]    # the session is still open
    c.hello()                                       # a repeated HELLO re-handshakes, the walk goes on
    assert c.status()["state"] == S["WALKING"]
    c.command("STOP")
    st = c.wait_for(lambda st: st["state"] in (S["STOPPING"], S["IDLE"]), timeout=2)
    assert st["state"] in (S["STOPPING"], S["IDLE"])


def _pin(s, *levels):
    """Control lines `estop-pin L` written at once (the SITL handles them in one go: no time passes)."""
    s.proc.stdin.write("".join(f"estop-pin {v}\n" for v in levels))
    s.proc.stdin.flush()
    first = s._readline(2.0).strip()             # select() for the first; the rest may already be buffered
    return [first] + [s.proc.stdout.readline().strip() for _ in levels[1:]]


def test_estop_input_glitch_ignored_held_latches_release_needs_clear(sitl):
    s = sitl()
    c = walking(s, link_timeout_ms=0)
    assert _pin(s, 1, 0) == ["ESTOP-PIN 1 ok", "ESTOP-PIN 0 ok"]    # a glitch shorter than the 20 ms debounce
    time.sleep(0.2)
    assert c.status()["state"] == S["WALKING"] and event_of(c, E["ESTOP_INPUT"]) is None
    assert _pin(s, 1) == ["ESTOP-PIN 1 ok"]                         # held (button pressed, wire cut)
    st = c.wait_for(lambda st: st["state"] == S["ESTOP"] and st["torque"] == 0, timeout=2)
    assert event_of(c, E["ESTOP_INPUT"], 1)["value"] >= 20000        # held for at least the debounce time
    with pytest.raises(Nack) as e:
        c.request("CLEAR")
    assert e.value.reason == N["ESTOP_INPUT"]
    assert _pin(s, 0) == ["ESTOP-PIN 0 ok"]                         # released: still latched
    time.sleep(0.1)
    assert c.status()["state"] == S["ESTOP"] and event_of(c, E["ESTOP_INPUT"], 0) is not None
    c.command("CLEAR")
    assert c.status()["state"] == S["IDLE"]


def test_marcha_estop_from_a_second_process_stops_a_running_walk(sitl, tmp_path):
    s = sitl()
    env = dict(os.environ, MARCHA_PORT=s.path)
    walk = subprocess.Popen([sys.executable, "-m", "marcha.cli", "walk", "--steps", "30", "--log",
                             str(tmp_path / "w.csv")], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        log = tmp_path / "w.csv"
        t0 = time.monotonic()
        while time.monotonic() - t0 < 60 and (not log.exists() or log.read_text().count("\n") < 30):
            time.sleep(0.1)
        es = subprocess.run([sys.executable, "-m", "marcha.cli", "estop"], env=env, capture_output=True, text=True,
                            timeout=30)
        out, err = walk.communicate(timeout=30)
    finally:
        if walk.poll() is None:
            walk.kill()
    # the walk holds the port: `marcha estop` writes its frame without reading it and sees the walk
    # report state ESTOP (confirmed, exit 0); the walk's link survived and it says how it ended
    assert es.returncode == 0, es.stderr
    assert "reports state ESTOP" in es.stdout, es.stdout
    assert walk.returncode == 1, err
    assert "emergency stop (an ESTOP from another process: `marcha estop`) after record" in err
    assert "lost" not in err                     # nothing taken from the walk's byte stream
    st = s.client()
    st.hello()
    assert st.status()["state"] == S["ESTOP"]


def test_walk_key_sends_estop(sitl, tmp_path):
    from marcha.cli.session import session
    from marcha.cli.walk import walk_session
    s = sitl()
    with session(s.path) as sess:
        pressed = []

        def keys():
            if len(sess.client.logs) >= 20 and not pressed:
                pressed.append(1)
                return "e"
            return ""
        r = walk_session(sess, tmp_path / "k.csv", 20, None, progress=False, keys=keys)
        st = sess.client.status()
    assert pressed and r["code"] == 1 and r["end"].startswith("emergency stop after record")
    assert st["state"] == S["ESTOP"] and st["torque"] == 0


def test_upload_is_checked_with_the_firmwares_rules_and_applied_whole(sitl, tmp_path):
    s = sitl()
    bad = tmp_path / "bad.toml"
    bad.write_text("[gait]\nLp = 40.0\n[app]\nlink_timeout_ms = 5\n")
    r = run("params", "--check", bad)                   # the host and the firmware agree: refused offline
    assert r.exit_code != 0 and "app.link_timeout_ms = 5" in r.output + r.stderr
    r = run("upload", bad, "--port", s.path)
    assert r.exit_code == 1 and "app.link_timeout_ms = 5 ms is not allowed" in r.stderr
    c = s.client()
    c.hello()
    gait0, app0 = c.get_params(GAIT), c.get_params(APP)
    # the firmware on its own: a set whose last group is refused changes nothing
    g = list(gait0)
    g[0] = 40000
    c.request("STAGE_PARAMS", group=GAIT, count=len(g), values=g)
    c.request("STAGE_PARAMS", group=GA, count=len(c.get_params(GA)), values=c.get_params(GA))
    with pytest.raises(Nack) as e:
        c.request("STAGE_PARAMS", group=APP, count=len(app0), values=[5, 300, 1, 1, 32, 32, 0, 0] + app0[8:])
    assert (e.value.reason, e.value.fields["field"], e.value.fields["min"]) == (N["PARAM"], 0, 20)
    with pytest.raises(Nack):
        c.request("COMMIT_PARAMS")
    assert (c.get_params(GAIT), c.get_params(APP)) == (gait0, app0)


def test_seed_over_the_whole_uint32_range_and_empty_file(sitl, tmp_path):
    s = sitl()
    p = tmp_path / "seed.toml"
    p.write_text("[ga]\nseed = 4294967295\n")
    r = run("upload", p, "--port", s.path)
    assert r.exit_code == 0, r.output + r.stderr
    r = run("info", "--port", s.path)
    line = next(l for l in r.output.splitlines() if l.strip().startswith("seed "))
    assert line.split()[1] == "4294967295"
    empty = tmp_path / "empty.toml"
    empty.write_text("# nothing\n")
    r = run("upload", empty, "--port", s.path)
    assert r.exit_code == 1 and "sets no field" in r.stderr and "--defaults" in r.stderr
    r = run("info", "--port", s.path)                  # nothing was sent: the seed is still there
    assert "4294967295" in r.output
    r = run("upload", empty, "--defaults", "--port", s.path)
    assert r.exit_code == 0, r.stderr
    r = run("info", "--port", s.path)
    seed = next(sp for sp in P.SPECS["ga"] if sp.name == "seed")
    assert next(l for l in r.output.splitlines() if l.strip().startswith("seed ")).split()[1] == str(seed.default)


def test_walk_on_a_terminal_reads_the_estop_key(sitl, tmp_path):
    """`marcha walk` with its stdin a terminal (a pty here): the e key sends ESTOP; the keys are shown."""
    import pty
    s = sitl()
    master, slave = pty.openpty()
    log = tmp_path / "t.csv"
    walk = subprocess.Popen([sys.executable, "-m", "marcha.cli", "walk", "--steps", "30", "--port", s.path,
                             "--log", str(log)], stdin=slave, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    os.close(slave)
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 60 and (not log.exists() or log.read_text().count("\n") < 30):
            time.sleep(0.1)
        os.write(master, b"e")
        out, err = walk.communicate(timeout=30)
    finally:
        if walk.poll() is None:
            walk.kill()
        os.close(master)
    assert walk.returncode == 1, err
    assert "keys: e or Space = emergency stop" in err and "emergency stop after record" in err
    c = s.client()
    c.hello()
    assert c.status()["state"] == S["ESTOP"]
