"""The host commands end to end against the real SITL firmware (build/native/marcha_sitl) over its pty.

Each test starts its own SITL (marcha.device.sitl.Sitl, built by `make sitl` if needed) with a fresh
EEPROM file and a fast simulated clock, and runs the `marcha` commands on its pty path exactly as
a user would (`--port /dev/pts/N`), or lets `--port sitl` start one.
"""
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from marcha.gait import params as P
from marcha.gait import paramfile
from marcha.cli import main
from marcha.device.protocol import PROTOCOL
from marcha.cli.plot import polygons_for_log
from marcha.device.log_zmp import played_zmp
from marcha.device.logs import read_log
from marcha.device.log_report import summary
from marcha.gait import playback
from marcha.optimize.played import multibody_zmp
from marcha.device.sitl import Sitl, build

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SPEED = 2.0                 # simulated seconds per real second (a tick is 5 ms of real time: robust under load)
GAIT_NAMES = [s.name for s in P.SPECS["gait"]]
N = P.GaitParams().samples_per_step   # default samples per step: a walk of k steps logs (k + 1) N records


@pytest.fixture(scope="module")
def binary():
    return build()


@pytest.fixture
def sitl(binary, tmp_path):
    s = Sitl(binary=binary, eeprom=tmp_path / "eeprom.bin", speed=SPEED).start()
    yield s
    s.stop()


def run(*args, env=None):
    return CliRunner(env=env).invoke(main, [str(a) for a in args])


def test_info_handshake_params_and_status(sitl):
    r = run("info", "--port", sitl.path)
    assert r.exit_code == 0, r.output
    assert f"protocol {PROTOCOL.version} (host speaks {PROTOCOL.version}), servo tick 100 Hz" in r.output
    assert "parameter store: no stored parameters (blank store), defaults loaded" in r.output          # a fresh EEPROM file
    assert "state IDLE, torque off" in r.output
    hc = next(s for s in P.SPECS["gait"] if s.name == "Hc")
    line = next(l for l in r.output.splitlines() if l.strip().startswith("Hc "))
    assert line.split()[1:] == [f"{hc.default:g}", "mm"]                  # the firmware's default = the definition's


def _servo_rows(output):
    import re
    return {int(l.split()[0]): l.split() for l in output.splitlines() if re.match(r"^\s*\d+\s+(right|left) q\d", l)}


def test_info_servo_table_matches_the_simulated_servos(sitl):
    assert run("torque", "on", "--port", sitl.path).exit_code == 0
    sitl.control("fault 14 overheat")           # dxl_sim: 90 deg C, above the 80 deg C limit
    time.sleep(0.3)                              # 0.6 s device time: every servo read several times
    r = run("info", "--port", sitl.path)
    assert r.exit_code == 0, r.output
    assert " ID  joint    position  goal  voltage   temp  error bits" in r.output
    rows = _servo_rows(r.output)
    sim = sitl.positions()
    assert sorted(rows) == sorted(sim) == list(range(9, 19))
    for sid, (_, side, q, pos, goal, volt, v_unit, temp, t_unit, *rest) in rows.items():
        assert int(goal) == sim[sid][1]                     # the goal the firmware wrote = the servo's
        assert abs(int(pos) - sim[sid][0]) <= 2             # present position (read <= 10 ticks ago)
        assert (volt, v_unit, t_unit) == ("12.0", "V", "C")  # dxl_sim default 12.0 V
        assert int(temp) == (90 if sid == 14 else 40)       # dxl_sim default 40 deg C
        if sid == 14:
            assert rest[0] == "overheating" and " ".join(rest[1:]) == "servo overheating (alarm)"
        else:
            assert rest == ["-", "ok"]


def _info_values(output):
    return {l.split()[0]: l.split()[1] for l in output.splitlines() if l.startswith("  ") and len(l.split()) > 1}


def test_upload_reads_back_verified_and_persists_across_a_restart(binary, tmp_path):
    ee = tmp_path / "ee.bin"
    p = tmp_path / "p.toml"
    p.write_text("[gait]\nLp = 50.0\nk = 3\n[ga]\npop = 16\n[app]\nlog_every = 2\n")
    with Sitl(binary=binary, eeprom=ee, speed=SPEED) as s:
        r = run("upload", p, "--port", s.path, "--persist")
        assert r.exit_code == 0, r.output
        for g, n in (("gait", len(P.SPECS["gait"])), ("ga", len(P.SPECS["ga"])), ("app", len(paramfile.app_param_specs()))):
            assert f"[{g}] {n} values uploaded and verified" in r.output
        assert "stored in the parameter store (EEPROM): it survives a restart" in r.output
    with Sitl(binary=binary, eeprom=ee, speed=SPEED) as s:                 # power cycle
        r = run("info", "--port", s.path)
        assert r.exit_code == 0 and "parameter store: stored parameters loaded" in r.output
        vals = _info_values(r.output)
        assert vals["Lp"] == "50" and vals["k"] == "3" and vals["pop"] == "16" and vals["log_every"] == "2"


def test_upload_without_persist_is_ram_only_and_with_persist_survives(tmp_path):
    """--port sitl with a file-backed EEPROM (MARCHA_SITL_EEPROM): each command is a restart."""
    env = {"MARCHA_SITL_EEPROM": str(tmp_path / "ee.bin"), "MARCHA_SITL_SPEED": "4"}
    stored = tmp_path / "stored.toml"
    stored.write_text("[gait]\nk = 4\n[app]\nlog_every = 3\n")
    trial = tmp_path / "trial.toml"
    trial.write_text("[gait]\nk = 6\n[app]\nlog_every = 5\n")
    r = run("upload", stored, "--port", "sitl", "--persist", env=env)
    assert r.exit_code == 0, r.output
    r = run("upload", trial, "--port", "sitl", env=env)                      # RAM only
    assert r.exit_code == 0, r.output
    assert "in RAM only: a restart brings back the stored parameters" in r.output
    r = run("info", "--port", "sitl", env=env)                               # a fresh SITL = restart
    assert r.exit_code == 0, r.output
    vals = _info_values(r.output)
    assert (vals["k"], vals["log_every"]) == ("4", "3")                      # the stored set, not the trial
    r = run("upload", trial, "--port", "sitl", "--persist", env=env)
    assert r.exit_code == 0, r.output
    vals = _info_values(run("info", "--port", "sitl", env=env).output)
    assert (vals["k"], vals["log_every"]) == ("6", "5")


def test_bad_file_sends_nothing_to_the_firmware(sitl, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[gait]\nEp = 80.0\n")
    r = run("upload", bad, "--port", sitl.path)
    assert r.exit_code == 1
    assert r.stderr.strip() == f"Error: {bad}: gait.Ep = 80 mm is not allowed: allowed range 0..60 mm (value outside its range)"
    c = sitl.client()
    c.hello()
    st = c.status()
    assert st["rx_errors"] == 0 and st["log_seq"] == 0
    assert c.get_params(0) == [s.to_c(s.default) for s in P.SPECS["gait"]]


def test_firmware_nack_is_reported_with_its_reason(sitl):
    assert run("estop", "--port", sitl.path).exit_code == 0
    r = run("walk", "--port", sitl.path, "--steps", 2, "--log", "/dev/null")
    assert r.exit_code == 5, r.output
    assert r.stderr.strip().startswith("Error: torque on: NACK TORQUE rejected: STATE (state ESTOP)")
    assert run("clear", "--port", sitl.path).exit_code == 0
    r = run("torque", "on", "--port", sitl.path)
    assert r.exit_code == 0, r.output


def test_start_with_torque_off_is_a_clear_nack(sitl):
    from marcha.cli.common import EXIT_NACK, CliError
    from marcha.cli.session import session
    with session(sitl.path) as s:
        s.request("PLAN")
        s.client.wait_for(lambda st: st["state"] == PROTOCOL.state["READY"], timeout=30, poll=0.02)
        with pytest.raises(CliError) as e:
            s.request("START", "start")
        assert s.client.status()["state"] == PROTOCOL.state["READY"]     # nothing changed
    assert e.value.exit_code == EXIT_NACK
    assert e.value.format_message() == ("start: NACK START rejected: TORQUE_OFF "
                                        "(the servos' torque is off: run `marcha torque on` first)")


def test_walk_logs_every_record_and_plots(sitl, tmp_path):
    log = tmp_path / "walk.csv"
    r = run("walk", "--port", sitl.path, "--steps", 2, "--log", log)
    assert r.exit_code == 0, r.output
    wl = read_log(log)
    assert len(wl) == 3 * N and wl.columns["index"].tolist() == list(range(3 * N)) and wl.notes == []
    late = int(wl.end.split(", ")[1].split()[0])            # "walk done: 3N records, M plan(s) late"
    assert wl.end == f"walk done: {3 * N} records, {late} plan(s) late"
    late_steps = {int(s) for s, f in zip(wl.columns["step"], wl.columns["flags"]) if f & 4}
    assert len(late_steps) == late                           # each late step's instants carry the late flag
    # the summary: the played trajectory's multi-body ZMP first (the logged joint angles), the point
    # mass's beside it, the firmware's planned-acceleration figures after them, labelled; the played
    # ZMP is the playback model's at the firmware's ticks
    app = dict(zip([a["name"] for a in PROTOCOL.app_params], map(int, wl.meta["app_c_values"].split())))
    sag_default = next(a["default"] for a in PROTOCOL.app_params if a["name"] == "sag_ff")
    assert len(app) == len(PROTOCOL.app_params) and app["sag_ff"] == sag_default   # the walk's [app] values, logged
    from marcha.cli.plot import planned_angles_for_log
    q0, note = planned_angles_for_log(wl)        # as the CLI: the sag feed-forward's offsets taken off
    s = summary(wl, polygons_for_log(wl), q_rad=q0, q_note=note)
    lines = r.output.splitlines()
    head = next(i for i, l in enumerate(lines) if l.startswith("played ZMP (the trajectory sent to the servos"))
    assert lines[head] == (f"played ZMP (the trajectory sent to the servos, multi-body): error mean "
                           f"{s['played_mean_mm']:.2f} mm, max {s['played_max_mm']:.2f} mm over {s['played_ticks']} servo ticks")
    assert lines[head + 1].startswith("played ZMP inside the support polygon: ")
    assert lines[head + 2].startswith("  (from the logged joint angles at the 10 ms servo ticks")
    assert lines[head + 3].startswith(f"played ZMP, point mass at the logged CoM: error mean {s['pm_mean_mm']:.2f} mm")
    assert lines[head + 4] == (f"planned acceleration (the optimizer's criterion), ZMP error before optimization: "
                               f"mean {s['err_before_mean_mm']:.2f} mm, max {s['err_before_max_mm']:.2f} mm")
    assert lines[head + 5].startswith("planned acceleration (the optimizer's criterion), ZMP error after optimization:")
    pz = played_zmp(wl, body="point mass")
    com = np.stack([wl.mm("com_x_um"), wl.mm("com_y_um"), wl.mm("com_z_um")], 1)
    tk = playback.ticks(len(wl), N, int(np.diff(wl.columns["time_us"])[0]))
    assert s["played_ticks"] == s["pm_ticks"] == len(tk.t) == len(pz.t_s)
    np.testing.assert_allclose(pz.zmp, multibody_zmp(tk.at(com)[:, None, :], np.array([1.0]), playback.TICK_S),
                               rtol=0, atol=1e-9)
    # the multi-body one: the link centres of the logged angles at the recovered hips, at the same ticks
    from marcha.device.log_zmp import hips_mm
    from marcha.model import kinematics as kin
    q, hip = wl.angles_rad(), hips_mm(wl)
    qt, ht = tk.at(q), tk.at(hip)
    cen = np.array([kin.link_centres(a[:5], a[5:], h) for a, h in zip(qt, ht)])
    np.testing.assert_allclose(played_zmp(wl).zmp, multibody_zmp(cen, kin.link_masses(), playback.TICK_S),
                               rtol=0, atol=1e-6)
    r = run("plot", log, "--out", tmp_path / "png")
    assert r.exit_code == 0, r.output
    # the four of every walk and the state estimate's (the SITL's simulated sensors: the torso level, the soles loaded)
    assert sorted(p.name for p in (tmp_path / "png").glob("*.png")) == [
        "cycles.png", "estimate.png", "fitness_generations.png", "zmp_error.png", "zmp_floor.png"]
    assert "planned acceleration (the optimizer's criterion), ZMP inside the support polygon:" in r.output
    assert "played ZMP inside the support polygon:" in r.output


def test_dropped_link_mid_walk_keeps_the_records(sitl, tmp_path):
    log = tmp_path / "cut.csv"
    p = subprocess.Popen([sys.executable, "-m", "marcha.cli", "walk", "--port", sitl.path, "--steps", "4",
                          "--log", str(log)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and p.poll() is None:
        if log.exists() and sum(1 for l in log.read_text().splitlines() if l[:1].isdigit()) >= 40:
            break
        time.sleep(0.01)
    sitl.proc.kill()                                   # the firmware dies: the pty hangs up
    out, err = p.communicate(timeout=30)
    assert p.returncode == 7, err
    wl = read_log(log)
    n = len(wl)
    assert 40 <= n < 5 * N and wl.columns["index"].tolist() == list(range(n))
    assert wl.end.startswith(f"link lost after record {n - 1} (step ")
    assert err.strip().splitlines()[-1].startswith(f"Error: link lost after record {n - 1}")
    assert f"({n} of {5 * N} records)" in out


def test_port_sitl_starts_one_for_the_command_and_stops_it(tmp_path):
    env = {"MARCHA_SITL_SPEED": str(SPEED), "MARCHA_SITL_EEPROM": str(tmp_path / "ee.bin")}
    r = run("info", "--port", "sitl", env=env)
    assert r.exit_code == 0, r.output
    assert r.output.startswith("port sitl (/dev/pts/")
    log = tmp_path / "w.csv"
    r = run("walk", "--port", "sitl", "--steps", 2, "--log", log, env=env)
    assert r.exit_code == 0, r.output
    wl = read_log(log)
    assert len(wl) == 3 * N and wl.meta["cycles_unit"] == "host ns (SITL --clock host)"   # from its HELLO_REPLY
    assert wl.meta["cycles_hz"] == "1000000000" and wl.meta["cycles_source"] == "HOST_NS"
    # one instant (T 1 s / N) of simulated time, in host ns: the SITL's clock runs 1:1 with real
    # time while the planner works, at any --speed
    assert float(wl.meta["budget_cycles"]) == 1e9 / N
    out = subprocess.run(["pgrep", "-f", str(tmp_path / "ee.bin")], capture_output=True, text=True).stdout
    assert out.strip() == ""                                            # no SITL left behind


def test_legacy_moves_the_simulated_servos(sitl, tmp_path):
    from marcha.model.robot import ROBOT
    traj = tmp_path / "t.csv"
    traj.write_text("time_s,right_hip_pitch,left_hip_pitch,right_knee\n0,0,0,0\n0.1,20,-20,-40\n")
    time.sleep(0.3)                                     # the boot pose is on the bus
    before = sitl.positions()
    r = run("legacy", "--port", sitl.path, "--rate", 20, traj)
    assert r.exit_code == 0, r.output
    assert "firmware: 9 legacy lines accepted, 0 rejected; state IDLE" in r.output
    time.sleep(0.3)
    after = sitl.positions()

    def goal(sid, joint_deg):                           # AX-18A: 1024 positions over 300 degrees, centre 512
        side, j = ("right", ROBOT.right_ids.index(sid)) if sid in ROBOT.right_ids else ("left", ROBOT.left_ids.index(sid))
        off = getattr(ROBOT, f"{side}_zero_offset_deg")[j]
        d = getattr(ROBOT, f"{side}_dir")[j]
        return 512 + (off + d * joint_deg) * 1024 / 300
    for sid, q in ((11, 20), (12, -20), (13, -40)):
        assert abs(after[sid][1] - goal(sid, q)) <= 1.0, (sid, after[sid], goal(sid, q))
    assert before[9][1] == after[9][1]                  # servos without a column did not move


def test_samples_per_step_above_the_firmware_limit_is_refused_before_sending(sitl, tmp_path):
    # the definition allows up to 500 samples per step (offline); its firmware_max 80 is APP_MAX_INSTANTS
    spec = next(s for s in P.SPECS["gait"] if s.name == "samples_per_step")
    assert (spec.max, spec.firmware_max) == (500, 80)
    header = (Path(__file__).resolve().parents[2] / "lib/gait_params/include/gait_params.h").read_text()
    assert "#define GAIT_P_SAMPLES_PER_STEP_FIRMWARE_MAX 80u" in header
    app_config = (Path(__file__).resolve().parents[2] / "lib/app/include/app_config.h").read_text()
    assert "#define APP_MAX_INSTANTS GAIT_P_SAMPLES_PER_STEP_FIRMWARE_MAX" in app_config
    for n in (100, 200, 500):                      # (81 is no divisor of T = 1 s in us)
        p = tmp_path / f"n{n}.toml"
        p.write_text(f"[gait]\nsamples_per_step = {n}\n")
        assert paramfile.load_params(p).gait.samples_per_step == n           # plan/optimize may use it
        r = run("upload", p, "--port", sitl.path)
        assert r.exit_code == 1, r.output                             # bad input, not a firmware NACK (5)
        assert r.stderr.strip().startswith(f"Error: {p}: gait.samples_per_step = {n} samples is not allowed: "
                                           "allowed range 4..80 samples (the firmware takes at most 80")
    p = tmp_path / "n40.toml"
    p.write_text("[gait]\nsamples_per_step = 40\n")
    assert run("upload", p, "--port", sitl.path).exit_code == 0             # within the firmware's limit
    c = sitl.client()
    c.hello()
    idx = P.SPECS["gait"].index(spec)
    assert c.get_params(0)[idx] == 40
    # the firmware still refuses a larger value that reaches it (another host), and nothing changes
    before = c.get_params(0)
    vals = list(before)
    vals[idx] = 100
    from marcha.device.link import Nack
    with pytest.raises(Nack) as e:
        c.set_params(0, vals)
    assert "PARAM" in str(e.value) and "100 outside 4..80" in str(e.value)
    assert c.get_params(0) == before
