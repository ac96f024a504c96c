"""Reliability under a real user's habits, end to end on the SITL firmware: a lost reply and a
lost event, a second terminal's `info` / `stop` / `walk` during a walk, a power cut at any byte of
a parameter save, the firmware's 32-bit clock across 2^31 and 2^32 us with a walk in progress, a
servo alarm and its recovery. Each test starts its own SITL with a fresh EEPROM file; the `marcha`
commands run as separate processes, as from a second terminal."""
import os
import signal
import subprocess
import sys
import time

import pytest

from marcha.device import link
from marcha.device.protocol import PROTOCOL
from marcha.device.logs import read_log
from marcha.gait.paramfile import defaults_param_file, field_names

S, E, N = PROTOCOL.state, PROTOCOL.event, PROTOCOL.nack
GAIT, GA, APP = 0, 1, 2
K = field_names("gait").index("k")

SITL_SPEED = 2.0      # the sitl fixture's default (conftest.py): 1000 ms of link timeout is 0.5 s here


@pytest.fixture
def env(tmp_path):
    return dict(os.environ, MARCHA_LOCK_DIR=str(tmp_path / "locks"), PYTHONUNBUFFERED="1")


def marcha(env, *args, timeout=60):
    return subprocess.run([sys.executable, "-m", "marcha.cli", *map(str, args)], env=env, capture_output=True,
                          text=True, timeout=timeout)


def start_walk(env, port, log, steps, *extra):
    return subprocess.Popen([sys.executable, "-m", "marcha.cli", "walk", "--port", port, "--steps", str(steps),
                             "--log", str(log), *extra], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def wait_records(log, n, proc, timeout=60):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout and proc.poll() is None:
        if log.exists() and sum(1 for line in log.read_text().splitlines() if line[:1].isdigit()) >= n:
            return
        time.sleep(0.05)
    raise AssertionError(f"fewer than {n} records in {log}")


def finish(proc, timeout=90):
    try:
        return proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()


def complete(log):
    wl = read_log(log)
    idx = wl.columns["index"].tolist()
    return wl, idx == list(range(len(idx))) and wl.records()["lost"] == 0


# ---------------------------------------------------------------- a lost reply, a lost event
def test_lost_status_replies_do_not_end_the_walk(sitl, env, tmp_path):
    """Three STATUS replies in a row lost on the link: the walk asks again by seq, its keep-alive
    holds the firmware's link, and it ends walk done with every record (it used to wait 2 s for
    the reply, sending nothing: the firmware's 1000 ms link timeout stopped the walk)."""
    s = sitl()
    log = tmp_path / "w.csv"
    w = start_walk(env, s.path, log, 6)
    wait_records(log, 40, w)
    assert s.control("drop STATUS 3") == "DROP STATUS 3 ok"
    out, err = finish(w)
    assert w.returncode == 0, err
    assert "walk done" in out
    wl, ok = complete(log)
    assert ok and len(wl) == 7 * 80, (len(wl), wl.end)       # 6 steps and the start phase, 80 instants each


def test_a_walk_names_a_link_loss_even_when_its_event_is_lost(sitl, env, tmp_path):
    """The walk's process frozen for 1.5 s (SIGSTOP: its keep-alive with it) while every EVENT is lost
    on the link: the firmware loses the link and stops; the walk, resumed, reads why from
    STATUS.end_reason (it used to report `stopped (STOP)`, no STOP having been sent)."""
    s = sitl()
    log = tmp_path / "w.csv"
    w = start_walk(env, s.path, log, 20)
    wait_records(log, 40, w)
    assert s.control("drop EVENT 1000") == "DROP EVENT 1000 ok"
    w.send_signal(signal.SIGSTOP)
    time.sleep(1.5)                      # 3 s of simulated time: 3 link timeouts
    w.send_signal(signal.SIGCONT)
    out, err = finish(w)
    assert w.returncode == 7, err
    assert "the firmware lost the host link" in err and "STOP" not in err, err
    assert read_log(log).end.startswith("the firmware lost the host link")


# ---------------------------------------------------------------- a second terminal
def test_info_from_a_second_terminal_leaves_the_walk_alone(sitl, env, tmp_path):
    s = sitl()
    log = tmp_path / "w.csv"
    w = start_walk(env, s.path, log, 60)          # 30 s here: longer than the infos take on a loaded machine
    wait_records(log, 40, w)
    infos = [marcha(env, "info", "--port", s.path) for _ in range(4)]
    assert w.poll() is None, "the walk ended before the infos were done"
    stop = marcha(env, "stop", "--port", s.path)
    out, err = finish(w)
    for r in infos:
        assert r.returncode == 0, r.stderr
        assert "is in use by `marcha walk`" in r.stdout and "read-only, nothing was sent" in r.stdout, r.stdout
        assert "state WALKING" in r.stdout, r.stdout
    assert stop.returncode == 0, stop.stderr
    assert w.returncode == 1 and "stopped by a STOP command from another process" in err, err
    wl, ok = complete(log)
    assert ok, wl.end                            # no record lost to the four infos
    # the port is free again: info talks to the device
    r = marcha(env, "info", "--port", s.path)
    assert r.returncode == 0 and "state IDLE" in r.stdout, r.stdout
    assert "the last walk ended: a STOP command (from this or another process)" in r.stdout, r.stdout


def test_stop_from_a_second_terminal_stops_the_walk_and_says_so(sitl, env, tmp_path):
    s = sitl()
    log = tmp_path / "w.csv"
    w = start_walk(env, s.path, log, 60)
    wait_records(log, 60, w)
    st = marcha(env, "stop", "--port", s.path)
    out, err = finish(w)
    assert st.returncode == 0, st.stderr
    assert "STOP sent; `marcha walk`" in st.stdout and "reports state" in st.stdout, st.stdout
    assert w.returncode == 1, err
    assert "stopped by a STOP command from another process (`marcha stop`) after record" in err, err
    wl, ok = complete(log)
    assert ok, wl.end                            # nothing taken from the walk's byte stream
    # on a free port `marcha stop` needs no handshake either and reports the state
    st = marcha(env, "stop", "--port", s.path)
    assert st.returncode == 0 and "acknowledged by the firmware; state IDLE" in st.stdout, st.stdout


def test_a_second_walk_or_upload_is_refused_while_one_walks(sitl, env, tmp_path):
    s = sitl()
    log = tmp_path / "w.csv"
    w = start_walk(env, s.path, log, 60)
    wait_records(log, 40, w)
    for args in (("walk", "--steps", 2, "--log", tmp_path / "w2.csv"), ("upload", "--defaults"),
                 ("torque", "off"), ("clear",)):
        r = marcha(env, *args, "--port", s.path)
        assert r.returncode == 9, (args, r.stderr)
        assert "is in use by `marcha walk`" in r.stderr and "nothing was sent" in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1
    assert w.poll() is None
    assert marcha(env, "stop", "--port", s.path).returncode == 0
    out, err = finish(w)
    assert w.returncode == 1 and "stopped by a STOP command from another process" in err, err
    assert complete(log)[1]


# ---------------------------------------------------------------- a power cut while saving
def boot_params(sitl, eeprom):
    s = sitl(eeprom=eeprom)
    c = s.client()
    h = c.hello()
    vals = {g: c.get_params(g) for g in (GAIT, GA, APP)}
    s.stop()
    return h, vals


def test_a_power_cut_at_any_byte_of_a_save_boots_the_set_before_it(sitl, tmp_path):
    """Set A saved, then a save of set B cut at (a sample of) every byte it writes: each torn
    image boots set A and says the other record is unusable (it used to boot the defaults at 241 of
    243 cut points); the whole image boots B."""
    ee = tmp_path / "ee.bin"
    s = sitl(eeprom=ee)
    c = s.client()
    c.hello()
    gait_a = c.get_params(GAIT)
    gait_a[K] = 9
    c.set_params(GAIT, gait_a)
    c.command("SAVE_PARAMS")
    before = ee.read_bytes()
    gait_b = list(gait_a)
    gait_b[K] = 13
    c.set_params(GAIT, gait_b)
    c.command("SAVE_PARAMS")
    s.stop()
    after = ee.read_bytes()
    changed = [i for i in range(len(after)) if after[i] != before[i]]
    assert changed and min(changed) >= 404                    # the second slot: set A's is untouched
    first, last = changed[0], changed[-1]
    cuts = sorted({first + 1, first + 2, last - 1, last, *range(first + 1, last, 9)})   # >= 1 changed byte written, not all
    for k in cuts:
        torn = bytearray(before)
        torn[:k] = after[:k]                                  # bytes in address order, the rest as they were
        ee.write_bytes(bytes(torn))
        h, vals = boot_params(sitl, ee)
        assert h["store_status"] == 3 and vals[GAIT][K] == 9, (k, h["store_status"], vals[GAIT][K])
        assert h["store_seq"] == 1
    ee.write_bytes(after)
    h, vals = boot_params(sitl, ee)
    assert h["store_status"] == 0 and h["store_seq"] == 2 and vals[GAIT][K] == 13


@pytest.mark.parametrize("cut", [1, 40, 150])
def test_a_power_cut_during_save_params_on_the_sitl(sitl, env, tmp_path, cut):
    """`--eeprom-cut N`: the SITL loses power after N bytes of the save; rebooted, `marcha info`
    says which set it loaded: the one saved before."""
    from marcha.device.sitl import Sitl
    ee = tmp_path / "ee.bin"
    s = sitl(eeprom=ee)
    c = s.client()
    c.hello()
    g = c.get_params(GAIT)
    g[K] = 9
    c.set_params(GAIT, g)
    c.command("SAVE_PARAMS")                                  # set A: saved
    s.stop()
    cutter = Sitl(binary=s.binary, eeprom=ee, speed=2.0, eeprom_cut=cut).start()
    try:
        c = cutter.client()
        c.hello()
        g[K] = 13
        c.set_params(GAIT, g)
        c.send("SAVE_PARAMS")                                 # set B: the power goes half way
        cutter.proc.wait(timeout=10)
        assert cutter.proc.returncode == 75
    finally:
        cutter.stop()
    s = sitl(eeprom=ee)
    r = marcha(env, "info", "--port", s.path)
    assert r.returncode == 0, r.stderr
    assert "parameter store: the older stored parameter set loaded" in r.stdout and "(save number 1)" in r.stdout
    assert " k " in r.stdout and any(line.split()[:2] == ["k", "9"] for line in r.stdout.splitlines()), r.stdout


# ---------------------------------------------------------------- the clock across 2^31 and 2^32 us
@pytest.mark.parametrize("wrap", [2 ** 31, 2 ** 32])
def test_a_walk_across_the_firmware_clocks_wrap(wrap):
    """The model clock at --speed 0 (deterministic), started 3 s before 2^31 or 2^32 us: a 6-step
    walk plays across the wrap with every record, evenly spaced, no fault (the simulated servos used
    to go deaf for all of [2^31, 2^32): 'servo 16 fault 1 before the first record')."""
    from marcha.device import logs
    from marcha.device.sitl import decode_output, run_script, walk_script
    out = decode_output(run_script(walk_script(steps=6), clock_start=wrap - 3_000_000))
    recs = [f for n, f in out if n == "LOG"]
    events = [PROTOCOL.event_name(f["code"]) for n, f in out if n == "EVENT"]
    assert events == ["BOOT", "WALK_DONE"], events
    assert len(recs) == 7 * 80 and [r["index"] for r in recs] == list(range(len(recs)))
    t = [r["time_us"] for r in recs]
    assert t[0] > 2 ** 31 and t[-1] < t[0] if wrap == 2 ** 32 else t[0] < wrap <= t[-1]   # it crossed
    assert {(b - a) % 2 ** 32 for a, b in zip(t, t[1:])} == {12_500}
    wl = logs.from_records(recs, {"tick_hz": "100"}, "walk done")
    tu = wl.columns["time_us"]
    assert tu[-1] - tu[0] == 12_500 * (len(recs) - 1) and (wl.t_s[1:] > wl.t_s[:-1]).all()   # no jump back on the host
    same = decode_output(run_script(walk_script(steps=6)))                   # the walk of a clock from 0
    assert [r["q_bam16"] for r in recs] == [f["q_bam16"] for n, f in same if n == "LOG"]


# ---------------------------------------------------------------- a servo alarm
def test_a_servo_alarm_is_recovered_by_clear_only_when_the_servo_allows_it(sitl, env, tmp_path):
    """Servo 13 overloaded during a walk: its Alarm Shutdown latches, the walk faults; `marcha clear`
    is refused while it is still overloaded and `marcha walk` refused with the servo named (START
    and PLAN used to be accepted and the next walk faulted after 4-6 records); once the load is
    off, `marcha clear` recovers it (Torque Limit rewritten) and a walk goes."""
    s = sitl()
    log = tmp_path / "w.csv"
    w = start_walk(env, s.path, log, 20)
    wait_records(log, 40, w)
    assert s.control("fault 13 overload") == "FAULT 13 overload ok"
    out, err = finish(w)
    assert w.returncode == 1 and "servo 13 fault" in err, err
    r = marcha(env, "clear", "--port", s.path)
    assert r.returncode == 5, r.stderr
    assert "CLEAR refused: servo 13 alarm latched: overload (error bits 0x20)" in r.stderr, r.stderr
    r = marcha(env, "walk", "--port", s.path, "--steps", 2, "--log", tmp_path / "w2.csv")
    assert r.returncode == 5 and "servo 13 alarm latched: overload" in r.stderr, r.stderr
    r = marcha(env, "info", "--port", s.path)
    assert "servo 13 alarm latched: overload (error bits 0x20): PLAN and START are refused" in r.stdout, r.stdout
    assert s.control("fault 13 clear") == "FAULT 13 clear ok"          # the load is off
    r = marcha(env, "clear", "--port", s.path)
    assert r.returncode == 0, r.stderr
    assert "recovered: servo 13 alarm latched: overload" in r.stdout, r.stdout
    r = marcha(env, "walk", "--port", s.path, "--steps", 2, "--log", tmp_path / "w3.csv")
    assert r.returncode == 0 and "walk done" in r.stdout, r.stderr


def test_an_overheated_servo_recovers_once_it_has_cooled(sitl, env):
    s = sitl()
    c = s.client()
    c.hello()
    c.command("TORQUE", on=1)
    assert s.control("fault 13 overheat") == "FAULT 13 overheat ok"      # 90 C, limit 75 C
    st = c.wait_for(lambda st: st["alarm_id"] == 13, timeout=5)
    assert st["alarm_error"] & 0x04 and st["state"] == S["IDLE"]        # latched while idle too
    with pytest.raises(link.Nack) as e:
        c.command("PLAN")
    assert e.value.reason == N["ALARM"] and e.value.fields["field"] == 13
    with pytest.raises(link.Nack) as e:
        c.command("CLEAR")                                              # still 90 C: it shuts down again
    assert e.value.reason == N["ALARM"] and "overheating" in str(e.value)
    assert s.control("fault 13 clear") == "FAULT 13 clear ok"            # cooled to 40 C
    c.command("CLEAR")
    assert c.status()["alarm_id"] == 0
    c.command("PLAN")
