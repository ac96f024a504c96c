"""SITL end to end over the pty: the firmware application (lib/app) on the simulated bus.

Each test starts build/native/marcha_sitl (built by `make sitl`) with its own EEPROM file and a
fast simulated clock, and talks to it with marcha.device.link.Client through pyserial."""
import time

import pytest
from cobs import cobs

from marcha.device.codec import encode_frame, pack
from marcha.device.link import Nack
from marcha.device.protocol import PROTOCOL

S = PROTOCOL.state
E = PROTOCOL.event
N = PROTOCOL.nack
# the app group's fields after the first eight (the sensors': imu_tau_ms, the sole gains) at their defaults
APP_REST = [a["default"] for a in PROTOCOL.app_params[8:]]
GAIT, GA, APP = 0, 1, 2
K_INDEX = 2      # gait parameter k (number of steps), index in data/params.toml
HARMONICS_INDEX = 11   # GA parameter harmonics (0: no on-line smoothing)
SMOOTHED = 0x10  # LOG flag bit 4: the window was smoothed (lib/app APP_INST_SMOOTHED)


SITL_SPEED = 20.0      # the sitl fixture's default (conftest.py)


def connect(s, k=2, link_timeout_ms=0):
    c = s.client()
    c.hello()
    gait = c.get_params(GAIT)
    gait[K_INDEX] = k
    c.set_params(GAIT, gait)
    c.set_params(APP, [link_timeout_ms, 300, 1, 1, 32, 32, 0, 0] + APP_REST)   # + servo margin, slope, punch, sag_ff, sag_fb
    c.command("TORQUE", on=1)
    return c


def plan_and_start(c):
    c.command("PLAN")
    c.wait_for(lambda st: st["state"] == S["READY"], timeout=20, poll=0.01)
    c.command("START")


def wait_state(c, states, timeout=20.0):
    return c.wait_for(lambda st: st["state"] in states, timeout=timeout, poll=0.02)


def events(c):
    return [e["code"] for e in c.events]


def test_handshake_upload_plan_walk_logs_complete_and_in_order(sitl):
    s = sitl()
    c = connect(s, k=2)
    hello = c.hello()
    assert hello["protocol_version"] == PROTOCOL.version and hello["tick_hz"] >= 100
    assert c.get_params(GAIT)[K_INDEX] == 2
    plan_and_start(c)
    st = wait_state(c, [S["IDLE"], S["FAULT"], S["ESTOP"]])
    time.sleep(0.05)
    assert st["state"] == S["IDLE"] and E["WALK_DONE"] in events(c)
    assert st["plans_late"] == 0 and st["log_dropped"] == 0
    logs = c.logs
    gait = c.get_params(GAIT)
    n = gait[12]                                   # samples_per_step
    assert len(logs) == st["log_seq"] and len(logs) % n == 0 and len(logs) >= 3 * n
    assert [l["index"] for l in logs] == list(range(len(logs)))
    assert [(l["step"], l["instant"]) for l in logs] == [(i // n, i % n) for i in range(len(logs))]
    assert all(b["time_us"] - a["time_us"] == gait[3] // n for a, b in zip(logs, logs[1:]))
    fields = {f.name for f in PROTOCOL.by_name["LOG"].fields}
    assert all(set(l) == fields for l in logs)
    assert all(l["flags"] & 0x03 for l in logs)            # optimized or kept by the gate, never late
    smoothing = c.get_params(GA)[HARMONICS_INDEX] > 0       # the defaults: 0, no smoothing (docs/optimizer.md)
    assert all(bool(l["flags"] & SMOOTHED) == smoothing for l in logs)   # each window smoothed, or none
    # the played-consistent defaults' gate keeps every reference pose (no generation run): the cycles only
    assert all(l["cycles"] > 0 for l in logs)
    # the walk goes forward: the ZMP reference ends ahead of where it started
    assert logs[-1]["zmp_ref_x_um"] - logs[0]["zmp_ref_x_um"] > 20000
    # the defaults keep the reference poses (the gate) and smooth each window: the planned-acceleration
    # ZMP after smoothing stays within 15 % of the unoptimized pose's on average (make sitl-walk: 1.50
    # against 1.38 mm); the played figure is the one that counts (test_log_played, test_cli_sitl)
    def err(l, k):
        return ((l[f"zmp_{k}_x_um"] - l["zmp_ref_x_um"]) ** 2 + (l[f"zmp_{k}_y_um"] - l["zmp_ref_y_um"]) ** 2) ** 0.5
    assert sum(err(l, "after") for l in logs) < 1.15 * sum(err(l, "before") for l in logs)


def test_smoothing_is_switched_off_by_zero_harmonics(sitl):
    s = sitl()
    c = connect(s, k=2)
    ga = c.get_params(GA)
    ga[HARMONICS_INDEX] = 0
    c.set_params(GA, ga)
    plan_and_start(c)
    st = wait_state(c, [S["IDLE"], S["FAULT"], S["ESTOP"]])
    time.sleep(0.05)
    assert st["state"] == S["IDLE"] and st["plans_late"] == 0
    assert c.logs and not any(l["flags"] & SMOOTHED for l in c.logs)
    assert all(l["flags"] & 0x03 for l in c.logs)


def test_bad_frames_and_parameters_rejected_without_side_effects(sitl):
    s = sitl()
    c = connect(s)
    gait0, ga0, app0 = c.get_params(GAIT), c.get_params(GA), c.get_params(APP)
    st0 = c.status()
    good = encode_frame(PROTOCOL.by_name["GET_STATUS"].id, 99, b"")
    raw = bytearray(cobs.decode(good[:-1]))
    raw[-1] ^= 0x55
    c.send_raw(cobs.encode(bytes(raw)) + b"\x00")             # CRC
    c.send_raw(b"\x01" * 300 + b"\x00")                      # too long
    with pytest.raises(Nack) as e:
        c.request("GET_PARAMS", check=False, group=7)        # out-of-range field
    assert (e.value.reason, e.value.fields["field"], e.value.fields["value"]) == (N["RANGE"], 0, 7)
    bad = list(gait0)
    bad[4] += 1000                                           # Tss + Tsd != T
    with pytest.raises(Nack) as e:
        c.set_params(GAIT, bad)
    assert e.value.reason == N["PARAM"] and e.value.fields["field"] in (3, 4, 5)
    with pytest.raises(Nack) as e:
        c.set_params(APP, [5, 300, 1, 1, 32, 32, 0, 0] + APP_REST)                     # link timeout 5 ms < 20
    assert e.value.reason == N["PARAM"] and e.value.fields["field"] == 0 and e.value.fields["min"] == 20
    with pytest.raises(Nack) as e:
        c.request("START")                                   # no plan
    assert e.value.reason == N["NO_PLAN"]
    time.sleep(0.1)
    st = c.status()
    assert st["rx_errors"] == st0["rx_errors"] + 3           # CRC, too long, and the range-refused GET_PARAMS
    assert (c.get_params(GAIT), c.get_params(GA), c.get_params(APP)) == (gait0, ga0, app0)
    assert st["state"] == S["IDLE"] and st["torque"] == 1
    nacks = [e.reason for e in c.rx_errors]
    assert nacks == []                                       # the device never sent a bad frame


def test_estop_reaches_safe_state_within_a_tick(sitl):
    s = sitl(speed=5.0)
    c = connect(s, k=4)
    plan_and_start(c)
    wait_state(c, [S["WALKING"]])
    time.sleep(0.1)
    c.command("ESTOP")
    st = c.status()
    assert st["state"] == S["ESTOP"]
    t0 = st["ticks"]
    time.sleep(0.05)
    st = c.status()
    assert st["torque"] == 0 and st["state"] == S["ESTOP"] and st["ticks"] > t0
    with pytest.raises(Nack):
        c.request("START")
    c.command("CLEAR")
    assert c.status()["state"] == S["IDLE"]


def test_link_loss_brings_the_walk_to_a_stop(sitl):
    s = sitl(speed=5.0)
    c = connect(s, k=6, link_timeout_ms=1000)
    plan_and_start(c)
    time.sleep(0.6)                 # 3 s simulated without a frame from the host
    st = c.status()
    assert E["LINK_LOST"] in events(c)
    assert st["state"] in (S["STOPPING"], S["IDLE"]) and st["step"] < 5
    wait_state(c, [S["IDLE"]])
    assert E["STOPPED"] in events(c)


@pytest.mark.parametrize("kind", ["silent", "overload", "overheat"])
def test_servo_fault_stops_the_walk_and_is_reported(sitl, kind):
    s = sitl(speed=5.0)
    c = connect(s, k=6)
    plan_and_start(c)
    wait_state(c, [S["WALKING"]])
    assert s.control(f"fault 13 {kind}") == f"FAULT 13 {kind} ok"
    st = wait_state(c, [S["FAULT"]], timeout=5)
    assert st["fault_id"] == 13
    ev = [e for e in c.events if e["code"] == E["SERVO_FAULT"]]
    assert ev and ev[0]["detail"] == 13
    held = s.positions()
    time.sleep(0.1)
    assert {i: g for i, (_, g) in s.positions().items()} == {i: g for i, (_, g) in held.items()}   # goals held


def test_eeprom_keeps_parameters_and_corruption_falls_back_to_defaults(sitl, tmp_path):
    ee = tmp_path / "ee.bin"
    s = sitl(eeprom=ee)
    c = connect(s, k=3)
    assert c.hello()["store_status"] == 1                    # first boot: blank store, defaults
    c.command("SAVE_PARAMS")
    s.stop()
    s = sitl(eeprom=ee)
    c = s.client()
    assert c.hello()["store_status"] == 0
    assert c.get_params(GAIT)[K_INDEX] == 3                  # survived the power cycle
    s.stop()
    data = bytearray(ee.read_bytes())
    data[40] ^= 0x10
    ee.write_bytes(bytes(data))
    s = sitl(eeprom=ee)
    c = s.client()
    hello = c.hello()
    assert hello["store_status"] == 2
    time.sleep(0.05)
    assert E["STORE_DEFAULTS"] in events(c)
    assert c.get_params(GAIT)[K_INDEX] != 3                  # the defaults, not the rotten record
    assert c.status()["store_status"] == 2


def test_legacy_mode_moves_the_simulated_servos(sitl):
    s = sitl()
    c = s.client()
    c.hello()
    c.command("LEGACY")              # acknowledged: the device is in legacy mode
    time.sleep(0.05)                 # many ticks (10 ms device time each, SITL speed 20) in legacy mode
    before = s.positions()
    # torque was off and no angle was received: no servo has been commanded (sim power-on goal 512)
    assert {i: g for i, (_, g) in before.items()} == {i: 512 for i in before}
    c.send_raw(b"K120\n")           # ID 11 (right hip pitch) to 120 deg = +30 deg from the zero pose
    c.send_raw(b"K999\nK12a\nZ90\nK\n" + b"K" + b"9" * 10 + b"\n")   # malformed: nothing moves
    time.sleep(0.3)
    after = s.positions()
    assert after[11][1] != before[11][1]                      # new goal for servo 11
    assert abs(after[11][0] - after[11][1]) < abs(before[11][0] - after[11][1])   # and it moves there
    # the servos that received no legacy angle keep their goals exactly
    assert {i: v[1] for i, v in after.items() if i != 11} == {i: v[1] for i, v in before.items() if i != 11}
    c.send_raw(b"\x00")             # back to frames
    time.sleep(0.05)
    st = c.status()
    assert st["legacy_lines"] == 1 and st["legacy_rejected"] == 5 and st["state"] == S["IDLE"]


def test_firmware_sources_link_for_cortex_m4_without_soft_float(tmp_path):
    """firmware/*.c (the core-free glue) + lib/ link for the Teensy 3.1 with no float call."""
    import re
    import shutil
    import subprocess
    from pathlib import Path
    if shutil.which("arm-none-eabi-gcc") is None:
        pytest.fail("arm-none-eabi-gcc not found: run `make setup`")
    repo = Path(__file__).resolve().parents[2]
    subprocess.run(["make", "-s", "-C", str(repo), f"FW_M4={tmp_path}", "firmware-m4"], check=True,
                   capture_output=True, text=True)
    elf = tmp_path / "marcha_fw.elf"
    syms = subprocess.run(["arm-none-eabi-nm", str(elf)], check=True, capture_output=True, text=True).stdout
    assert re.search(r" T fw_init$", syms, re.M) and re.search(r" T app_poll$", syms, re.M)
    assert not re.search(r"__aeabi_[fd](add|sub|mul|div|cmp)|__aeabi_[ui]2[fd]", syms)
    size = subprocess.run(["arm-none-eabi-size", str(elf)], check=True, capture_output=True, text=True).stdout
    text, data, bss = map(int, size.splitlines()[1].split()[:3])
    assert text < 256 * 1024 and data + bss < 32 * 1024     # Teensy 3.1: 256 KB flash, half of 64 KB RAM


def test_stdio_mode_answers_the_handshake(binary, tmp_path):
    import subprocess
    from marcha.device.codec import FrameDecoder, unpack
    hello = encode_frame(PROTOCOL.by_name["HELLO"].id, 1, pack("HELLO", protocol_version=PROTOCOL.version))
    p = subprocess.Popen([str(binary), "--stdio", "--speed", "0", "--eeprom", str(tmp_path / "e.bin")],
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    try:
        p.stdin.write(hello)
        p.stdin.flush()
        dec, names, deadline = FrameDecoder(), [], time.monotonic() + 5
        while "HELLO_REPLY" not in names and time.monotonic() < deadline:
            for f in dec.feed(p.stdout.read1(256)):
                names.append(unpack(f.type, f.payload)[0])
        assert names[0] == "EVENT" and "HELLO_REPLY" in names
    finally:
        p.kill()
        p.wait()


def test_planner_applies_the_windowed_hip_correction_as_python(sitl):
    """[ga] correct = 2: the firmware planner corrects each window's hip (ga_correct_begin/step) before
    its GA; with the gate keeping the reference pose (threshold 50 mm, no warm start, max_step 45 deg,
    no smoothing) every kept instant's CoM is that of the IK pose at the hip of
    marcha.optimize.consistent.windowed_reference, the Python twin."""
    import numpy as np

    from marcha.gait import params as P
    from marcha.gait import reference as gaitref
    from marcha.model import kinematics as kin
    from marcha.optimize import consistent

    s = sitl()
    c = connect(s, k=2)
    names = [sp.name for sp in P.SPECS["ga"]]
    spec = {sp.name: sp for sp in P.SPECS["ga"]}
    ga = c.get_params(GA)
    for name, v in (("threshold", 50.0), ("harmonics", 0), ("warm_start", 0), ("max_step", 45.0), ("correct", 2)):
        ga[names.index(name)] = spec[name].to_c(v)
    c.set_params(GA, ga)
    plan_and_start(c)
    st = wait_state(c, [S["IDLE"], S["FAULT"], S["ESTOP"]], timeout=60)
    time.sleep(0.05)
    assert st["state"] == S["IDLE"] and st["plans_late"] == 0
    logs = c.logs
    ref = gaitref.reference(P.make("gait", {"k": 2}))
    win = consistent.windowed_reference(ref, 2)
    q = consistent.ik_walk(win.hip, win.foot)
    m = kin.link_masses()
    com = (m[None, :, None] * consistent.link_centres_walk(q, win.hip)).sum(1) / m.sum()
    n = len(ref.zmp)
    kept = [l for l in logs if l["flags"] & 0x02 and l["index"] < n]
    assert len(kept) > 0.8 * n
    d = np.array([[l["com_x_um"] / 1000.0 - com[l["index"], 0], l["com_y_um"] / 1000.0 - com[l["index"], 1]] for l in kept])
    plain = consistent.ik_walk(ref.hip, ref.foot)
    com0 = (m[None, :, None] * consistent.link_centres_walk(plain, ref.hip)).sum(1) / m.sum()
    moved = np.abs(com[:, :2] - com0[:, :2]).max()
    print(f"firmware vs Python CoM of the corrected IK walk: max {np.abs(d).max():.3f} mm over {len(kept)} kept "
          f"instants of {n} (the correction moves the CoM by up to {moved:.1f} mm)")
    assert moved > 3.0
    assert np.abs(d).max() < 0.1


@pytest.mark.parametrize("sag_ff", [0, 100])
def test_the_logs_multi_body_played_zmp_is_marcha_optimize_played_of_the_same_plan(sitl, sag_ff):
    """A SITL walk whose plan is known on the host: the gate keeps every instant's reference pose
    (threshold 50 mm, no warm start, max_step 45 deg, no smoothing, no hip correction), so the
    firmware plans the plain-IK walk of marcha.optimize.walks.walk_joints(..., "ik"). From its log
    alone (LOG.q_bam16 and the CoM): the recovered hip is the planned one within 0.01 mm, the logged
    angles the planned ones within 0.01 deg (bam16 rounding 0.0027 deg + lib/gait_optimizer's
    fixed-point IK), and the multi-body played ZMP is marcha.optimize.played's of the same plan at the
    same ticks within 0.5 mm mean, 2 mm max (measured 0.18 / 0.97 mm), nearer than the point mass at
    the logged CoM (1.1 / 4.0 mm). With [app] sag_ff = 100 the logged goals hold the feed-forward's
    offsets (up to 2.8 deg; marcha.optimize.sag's within 0.01 deg): the host takes them off
    (marcha.cli.plot.planned_angles_for_log) to the same tolerances; left on, the hip is 0.8 mm off
    and the multi-body ZMP spikes at the support changes (37 mm)."""
    import numpy as np

    from marcha.cli.plot import planned_angles_for_log
    from marcha.device import logs as L
    from marcha.device import log_zmp
    from marcha.device import log_report
    from marcha.gait import params as P
    from marcha.optimize import played, sag
    from marcha.optimize.walks import walk_joints

    s = sitl()
    c = connect(s, k=2)
    app = [0, 300, 1, 1, 32, 32, sag_ff, 0] + APP_REST
    c.set_params(APP, app)
    names = [sp.name for sp in P.SPECS["ga"]]
    spec = {sp.name: sp for sp in P.SPECS["ga"]}
    ga = c.get_params(GA)
    for name, v in (("threshold", 50.0), ("harmonics", 0), ("warm_start", 0), ("max_step", 45.0), ("correct", 0)):
        ga[names.index(name)] = spec[name].to_c(v)
    c.set_params(GA, ga)
    gait = c.get_params(GAIT)
    plan_and_start(c)
    st = wait_state(c, [S["IDLE"], S["FAULT"], S["ESTOP"]], timeout=60)
    time.sleep(0.05)
    assert st["state"] == S["IDLE"] and st["plans_late"] == 0
    recs = list(c.logs)
    assert all(r["flags"] & 0x02 for r in recs)               # every instant the gate's reference pose
    wl = L.from_records(recs, {"tick_hz": "100", "gait_c_values": " ".join(map(str, gait)),
                               "app_c_values": " ".join(map(str, app))}, "walk done")
    d0 = P.default_params()
    ref, q, hip = walk_joints(d0.__class__(P.make("gait", {"k": 2}), d0.ga.replace(correct=0)), "ik")
    n = len(q)
    assert len(wl) == 3 * 80 and n < len(wl)                  # the final window: the final sample repeated
    qp, note = planned_angles_for_log(wl)
    if sag_ff:
        g = wl.angles_rad()
        want_g = sag.compensate(ref, q, hip, dict(zip([a["name"] for a in PROTOCOL.app_params], app)))
        assert np.degrees(np.abs(want_g - q).max()) > 1.0       # the offsets are there
        assert np.degrees(np.abs(g[:n] - want_g).max()) < 0.01
        assert note.startswith("[app] sag_ff 100 %") and np.abs(log_zmp.hips_mm(wl)[:n] - hip).max() > 0.3
        spiky = log_zmp.played_zmp(wl)                                # the goals' ZMP, not the plan's
        assert np.linalg.norm(spiky.zmp - played.played_figures(ref, q, hip).zmp, axis=1).max() > 10.0
    else:
        assert qp is None and note is None
        qp = wl.angles_rad()
    assert np.degrees(np.abs(qp[:n] - q).max()) < 0.01
    hr = log_zmp.hips_mm(wl, qp)
    assert np.abs(hr[:n] - hip).max() < 0.01, np.abs(hr[:n] - hip).max(axis=0)
    mb = played.played_figures(ref, q, hip)
    pz = log_zmp.played_zmp(wl, q_rad=qp)
    pm = log_zmp.played_zmp(wl, body="point mass")
    assert pz.body == "multi-body" and len(pz.t_s) == len(mb.t) and pz.valid.all()
    d = np.linalg.norm(pz.zmp - mb.zmp, axis=1)
    dp = np.linalg.norm(pm.zmp - mb.zmp, axis=1)
    print(f"sag_ff {sag_ff}: log's multi-body played ZMP vs marcha.optimize.played: mean {d.mean():.3f} mm, "
          f"max {d.max():.3f} mm; point mass: mean {dp.mean():.3f}, max {dp.max():.3f} mm")
    assert d.mean() < 0.5 and d.max() < 2.0
    assert dp.mean() > 2 * d.mean()
    s_ = log_report.summary(wl, log_zmp.polygons_for_log(wl), q_rad=qp, q_note=note)
    assert s_["played_body"] == "multi-body"
    assert abs(s_["played_mean_mm"] - float(mb.error.mean())) < 0.2


def test_a_window_whose_gate_fails_everywhere_degrades_by_design_not_late(sitl):
    """[ga] threshold 0 with the planned-acceleration fitness (fitness 0) on the uncorrected hip
    (correct 0): the gate fails at every instant, so the GA searches at every instant (pop 12, 12
    generations: up to 145 evaluations each). The planner keeps each window's GA within its
    evaluation budget (lib/app APP_MARCHA_WINDOW_EVALS, 4,000 without the hip correction): the first
    instants search in full, the later ones run fewer generations, each flagged degraded in LOG
    (bit 5); no plan is late, no tick more than a tick late (SITL --clock model: the slices' modelled
    cost on the simulated clock)."""
    from marcha.gait import params as P
    DEGRADED = 0x20
    s = sitl(clock="model")
    c = connect(s, k=2)
    names = [sp.name for sp in P.SPECS["ga"]]
    spec = {sp.name: sp for sp in P.SPECS["ga"]}
    ga = c.get_params(GA)
    for name, v in (("threshold", 0.0), ("correct", 0), ("fitness", 0)):
        ga[names.index(name)] = spec[name].to_c(v)
    c.set_params(GA, ga)
    gens = ga[names.index("gens")]
    plan_and_start(c)
    st = wait_state(c, [S["IDLE"], S["FAULT"], S["ESTOP"]], timeout=120)
    time.sleep(0.05)
    assert st["state"] == S["IDLE"] and E["WALK_DONE"] in events(c)
    assert st["plans_late"] == 0 and E["PLAN_LATE"] not in events(c) and E["TICK_LATE"] not in events(c)
    logs = c.logs
    assert logs and all(l["flags"] & 0x01 for l in logs)           # the gate failed: every instant searched
    assert not any(l["flags"] & 0x04 for l in logs)                 # none played on the reference pose
    degraded = [l for l in logs if l["flags"] & DEGRADED]
    assert len(degraded) > len(logs) // 4
    assert all(l["generations"] < gens for l in degraded)
    for step in {l["step"] for l in logs}:   # each window: searched in full first, degraded at its end
        w = [l for l in logs if l["step"] == step]
        assert not w[0]["flags"] & DEGRADED and w[-1]["flags"] & DEGRADED, step
