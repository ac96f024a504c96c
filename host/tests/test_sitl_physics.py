"""The SITL's lockstep physics interface (firmware/sitl/lockstep.h, marcha.physics.bridge) with the
project's physics world (marcha.physics.world.World), and the SITL's deterministic clock (--clock model).
The frames themselves (codec, refusals, handshake): test_lockstep_frames.py.
"""
from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

from marcha.device import sitl
from marcha.physics import bridge, lockstep as B
from test_lockstep_frames import FW_SENSORS, STATE_BYTES, commands, recrc, state_frame

BRIDGE_CMD = sitl.PHYSICS_CMD


# ---------------------------------------------------------------- the server as a process
def _server(stdin: bytes) -> subprocess.CompletedProcess:
    return subprocess.run(BRIDGE_CMD.split(), input=stdin, capture_output=True, timeout=60)


def test_server_steps_the_world_and_answers():
    """300 frames holding the servos at a bent-knee pose: the bridge answers each frame in order, the
    robot stands on its soles (torso height, level), the servos read near their goals."""
    goal = [512, 600, 350, 590, 512, 512, 424, 674, 434, 512]   # knees bent, soles near level
    frames = b"".join(B.encode_command(i, i * 1000, 1000, [dict(s, goal=g) for s, g in zip(commands(), goal)])
                      for i in range(300))
    r = _server(B.handshake_line(10, 1000) + frames)
    assert r.returncode == 0, r.stderr
    head, _, rest = r.stdout.partition(b"\n")
    assert B.parse_handshake_answer(head + b"\n").startswith("marcha.physics")
    assert len(rest) == 300 * B.state_size(10)
    size = B.state_size(10)
    states = [B.decode_state(rest[i * size:(i + 1) * size], 10, i, (i + 1) * 1000) for i in range(300)]
    last = states[-1]
    x, y, z, roll, pitch, yaw = last["body"]
    assert 0.18 < z < 0.23 and abs(roll) < 0.05 and abs(pitch) < 0.1
    for s, g in zip(last["servos"], goal):
        assert abs(s["present_position"] - g) <= 8          # compliance margin + slope under load
        assert s["voltage_dv"] == 120
    assert states[0]["body"][2] == pytest.approx(states[10]["body"][2])   # on the stand: not stepped yet


def test_server_senses_with_the_configured_parts():
    """The command's IMU configuration is what the state's data registers use: asleep (power-on)
    they read 0; configured as the firmware does (+-4 g, +-500 deg/s, DLPF 3) the robot on its stand
    reads 1 g on z within the zero-g and scale bounds, no rate beyond the zero-rate offset; once
    released and standing, the cells carry the robot (truth: the feet's forces sum to its weight)."""
    goal = [512, 600, 350, 590, 512, 512, 424, 674, 434, 512]
    cmds = [[dict(s, goal=g) for s, g in zip(commands(), goal)]] * 600
    frames = b"".join(B.encode_command(i, i * 1000, 1000, c, None if i < 5 else FW_SENSORS) for i, c in enumerate(cmds))
    r = _server(B.handshake_line(10, 1000) + frames)
    assert r.returncode == 0, r.stderr
    rest = r.stdout.partition(b"\n")[2]
    st = [B.decode_state(rest[i * STATE_BYTES:(i + 1) * STATE_BYTES], 10, i, (i + 1) * 1000) for i in range(600)]
    assert st[2]["imu"] == (0,) * 7                             # power-on: asleep
    ax, ay, az, temp, gx, gy, gz = st[15]["imu"]                 # on the stand
    assert abs(az - 8192) < 8192 * 0.12 and abs(ax) < 8192 * 0.08 and abs(ay) < 8192 * 0.08
    assert max(abs(gx), abs(gy), abs(gz)) < 20.0 * 65.5 + 30
    assert temp == round((25.0 - 36.53) * 340)
    assert st[15]["truth"]["right_force_mn"] == 0 and max(st[15]["adc"]) < 10          # held: feet unloaded
    t = st[-1]["truth"]
    assert t["right_loaded"] and t["left_loaded"]
    weight_mn = 1513.7e-3 * 9.80665 * 1000
    assert t["right_force_mn"] + t["left_force_mn"] == pytest.approx(weight_mn, rel=0.03)
    assert min(st[-1]["adc"]) > 400                              # every cell loaded
    assert 160_000 < t["com_z_um"] < 190_000


def test_server_refuses_other_version_and_bad_frames():
    r = _server(B.handshake_line(10, 1000, version=1))
    assert r.returncode == 2
    assert r.stdout == (b"MARCHA-LOCKSTEP 2 error version 1 not supported (this server speaks version 2) "
                        b"(no sensor fields: rebuild the SITL)\n")
    assert b"bridge: handshake refused: version 1 not supported" in r.stderr
    good = B.encode_command(0, 0, 1000, commands())
    r = _server(B.handshake_line(10, 1000) + good + b"\x01\x02\x03")        # short second frame
    assert r.returncode == 3 and b"frame 1: short command frame: 3 of 172 bytes" in r.stderr
    assert b"Traceback" not in r.stderr
    r = _server(B.handshake_line(10, 1000) + B.encode_command(1, 1000, 1000, commands()))   # skipped frame 0
    assert r.returncode == 3 and b"frame number 1, expected 0" in r.stderr
    r = _server(B.handshake_line(10, 1000) + os.urandom(172))
    assert r.returncode == 3 and b"frame 0: command frame magic" in r.stderr
    r = _server(B.handshake_line(10, 1000) + B.encode_command(0, 0, 1000, commands(), dict(FW_SENSORS, adc_bits=9)))
    assert r.returncode == 3 and b"frame 0: command adc_bits 9: one of 8, 10, 12, 16" in r.stderr


# ---------------------------------------------------------------- the SITL against a physics process
def _bad_physics(answer_py: str) -> str:
    return f"{sys.executable} -c \"import sys; sys.stdin.buffer.readline(); {answer_py}; sys.stdout.flush()\""


def _state_py(**over) -> str:
    """python code writing the reply to frame 0 as a good state frame with fields replaced (_state)."""
    body = state_frame(**over)[:-4]
    import struct
    fixed = bytearray(body)
    struct.pack_into("<IQ", fixed, 4, 0, 1000)                  # frame 0 answered at 1000 us
    return f"bytes.fromhex('{recrc(bytes(fixed)).hex()}')"


@pytest.mark.parametrize("answer, reason", [
    # a version-1 server that checks the version (the project's earlier bridge) and one that does not
    ("sys.stdout.write('MARCHA-LOCKSTEP 1 error version 2 not supported (this server speaks version 1)\\n')",
     "handshake refused by the physics (it speaks lockstep version 1, this SITL version 2): version 2 not supported"),
    ("sys.stdout.write('MARCHA-LOCKSTEP 1 ok old-sim\\n')",
     "the physics speaks version 1, this SITL version 2 (version 2 carries the IMU and the soles: a version-1 "
     "physics has no sensors)"),
    ("sys.stdout.write('MARCHA-LOCKSTEP 3 ok future-sim\\n')", "the physics speaks version 3, this SITL version 2"),
    ("sys.stdout.write('MARCHA-LOCKSTEP 2 error servos=10 unsupported\\n')", "handshake refused by the physics"),
    ("sys.stdout.write('hello\\n')", "answer is not"),
    ("pass", "closed its output"),
    ("sys.stdout.write('MARCHA-LOCKSTEP 2 ok x\\n'); sys.stdout.flush(); sys.stdin.buffer.read(172); "
     "sys.stdout.buffer.write(b'MLST' + bytes(214))", "CRC-32 mismatch"),
    ("sys.stdout.write('MARCHA-LOCKSTEP 2 ok x\\n'); sys.stdout.flush(); sys.stdin.buffer.read(172); "
     "sys.stdout.buffer.write(b'MLST' + bytes(20))", "short frame"),
    # a version-1 state frame (128 bytes) after a version-2 handshake: short
    ("sys.stdout.write('MARCHA-LOCKSTEP 2 ok x\\n'); sys.stdout.flush(); sys.stdin.buffer.read(172); "
     "sys.stdout.buffer.write(b'MLST' + bytes(124))", "short frame"),
    ("sys.stdout.write('MARCHA-LOCKSTEP 2 ok x\\n'); sys.stdout.flush(); sys.stdin.buffer.read(172); "
     f"sys.stdout.buffer.write({_state_py(adc5=4096)})", "state adc channel 5 4096 outside 0..4095 (adc_bits 12)"),
    ("sys.stdout.write('MARCHA-LOCKSTEP 2 ok x\\n'); sys.stdout.flush(); sys.stdin.buffer.read(172); "
     f"sys.stdout.buffer.write({_state_py(flags=0x13)})", "state flags has unknown bits"),
    ("sys.stdout.write('MARCHA-LOCKSTEP 2 ok x\\n'); sys.stdout.flush(); sys.stdin.buffer.read(172); "
     f"sys.stdout.buffer.write({_state_py(reserved=7)})", "reserved u16 at offset 18 is not 0"),
    ("sys.stdout.write('MARCHA-LOCKSTEP 2 ok x\\n'); sys.stdout.flush(); sys.stdin.buffer.read(172); "
     f"sys.stdout.buffer.write({_state_py(right_force_mn=50)})", "state truth right foot loaded (flag) with 50 mN"),
    ("sys.stdout.write('MARCHA-LOCKSTEP 2 ok x\\n'); sys.stdout.flush(); sys.stdin.buffer.read(172); "
     f"sys.stdout.buffer.write({_state_py(left_cop_y_um=9)})", "state truth left foot: flag clear needs"),
    ("sys.stdout.write('MARCHA-LOCKSTEP 2 ok x\\n'); sys.stdout.flush(); sys.stdin.buffer.read(172); "
     f"sys.stdout.buffer.write({_state_py(omega_z_udeg_s=-2_000_000_001)})", "state truth omega_z_udeg_s -2000000001"),
    ("sys.stdout.write('MARCHA-LOCKSTEP 2 ok x\\n'); sys.stdout.flush(); sys.stdin.buffer.read(172); "
     f"sys.stdout.buffer.write({_state_py(flags=0x06, torso2=1)})", "state body: flag bit 0 clear"),
])
def test_sitl_refuses_bad_physics(answer, reason, tmp_path):
    (tmp_path / "s").write_text("100000 quit\n")
    r = subprocess.run([str(sitl.build()), "--script", str(tmp_path / "s"), "--eeprom", str(tmp_path / "e"),
                        "--physics", _bad_physics(answer)], capture_output=True, timeout=60)
    assert r.returncode == 3, r
    assert reason in r.stderr.decode(), r.stderr
    assert r.stdout == b""                       # nothing ran: no frame reached the host link


def test_sitl_refuses_a_bridge_of_another_version(tmp_path):
    """The real bridge refuses a SITL of another lockstep version (here: a SITL stand-in line)."""
    r = subprocess.run(BRIDGE_CMD.split(), input=b"MARCHA-LOCKSTEP 7 servos=10 step_us=1000\n",
                       capture_output=True, timeout=60)
    assert r.returncode == 2
    assert r.stdout == b"MARCHA-LOCKSTEP 2 error version 7 not supported (this server speaks version 2)\n"


def test_sitl_sensors_reach_the_physics_and_come_back(tmp_path):
    """The SITL's simulated MPU-6050 in physics mode, driven through its I2C port by control lines:
    WHO_AM_I, the power-on registers and then the configuration the firmware writes at boot go out in
    the command frames (the bridge's --sensors trace), the data registers come back from the physics
    (1 g on z), the ADC counts too;
    `imu absent` clears the command's present bit and the chip stops acknowledging."""
    import time
    trace = tmp_path / "sens.csv"
    with sitl.Sitl(eeprom=tmp_path / "e.bin", speed=1.0,
                   physics=f"{BRIDGE_CMD} --sensors {trace} --trace-every-ms 1") as s:
        assert s.i2c_read(0x68, 0x75, 1) == (0, b"\x68")          # WHO_AM_I
        # the firmware configured the chip at boot (lib/mpu6050: PWR_MGMT_1, then SMPLRT_DIV .. ACCEL_CONFIG)
        assert s.i2c_read(0x68, 0x6B, 1) == (0, b"\x01")
        assert s.i2c_read(0x68, 0x19, 4) == (0, bytes([0x00, 0x03, 0x08, 0x08]))
        time.sleep(0.3)
        d = s.imu_data()
        assert abs(d[2] - 8192) < 8192 * 0.12 and d[3] == round((25.0 - 36.53) * 340)
        r, counts = s.adc()
        assert r == 0 and len(counts) == 8 and max(counts) < 10  # on the stand: unloaded
        tr = s.truth()
        assert tr is not None and 160_000 < tr["com_um"][2] < 190_000
        assert s.i2c_read(0x69, 0x75, 1)[0] == -1                 # nobody at 0x69
        s.fault("imu absent")
        assert s.i2c_read(0x68, 0x75, 1)[0] == -1 and s.imu_data() is None
        time.sleep(0.2)
        s.fault("imu ok")
        assert s.i2c_read(0x68, 0x75, 1) == (0, b"\x68")
    rows = _trace(trace)
    cfg = [(r["pwr_mgmt_1"], r["config"], r["gyro_config"], r["accel_config"], r["imu_flags"]) for r in rows]
    assert cfg[0] == (0x40, 0, 0, 0, 1)                               # the first frame: before the firmware's boot
    assert (0x01, 3, 8, 8, 1) in cfg and (0x01, 3, 8, 8, 0) in cfg    # configured, then absent
    assert all(r["adc_bits"] == 12 and r["adc_averaging"] == 4 for r in rows)


def _trace(path: Path) -> list[dict]:
    import csv
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def _logs(out: bytes) -> tuple[list[dict], list[str]]:
    from marcha.device.protocol import PROTOCOL
    msgs = sitl.decode_output(out)
    assert not [m for n, m in msgs if n == "NACK"], msgs
    return [m for n, m in msgs if n == "LOG"], [PROTOCOL.event_name(m["code"]) for n, m in msgs if n == "EVENT"]


def test_sitl_physics_walk_is_deterministic_and_ends_standing(tmp_path):
    """A 2-step walk in physics, run at speed 0 and at speed 2: the same host link output bit for bit
    (LOG records, events, times) and the same physics trace; the walk is done and the robot stands."""
    script = sitl.walk_script(steps=2, start_us=1_000_000, quit_us=5_500_000)
    a = sitl.run_script(script, physics=f"{BRIDGE_CMD} --trace {tmp_path / 'a.csv'}", speed=0)
    b = sitl.run_script(script, physics=f"{BRIDGE_CMD} --trace {tmp_path / 'b.csv'}", speed=2)
    assert hashlib.sha256(a).hexdigest() == hashlib.sha256(b).hexdigest()
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    logs, events = _logs(a)
    assert "WALK_DONE" in events and "PLAN_LATE" not in events
    assert len(logs) == 240 and [l["index"] for l in logs] == list(range(240))
    assert all(l["cycles"] % 72 == 0 and l["cycles"] > 0 for l in logs)   # simulated 72 MHz cycles
    tr = _trace(tmp_path / "a.csv")
    walk = [r for r in tr if r["time_s"] >= 1.0]
    assert min(r["torso_z_m"] for r in walk) > 0.19                     # never fell or crouched
    assert max(max(abs(r["roll_deg"]), abs(r["pitch_deg"])) for r in walk) < 15.0
    end = tr[-1]
    assert end["time_s"] == pytest.approx(5.5, abs=0.011)
    assert end["torso_z_m"] > 0.20 and abs(end["roll_deg"]) < 5 and abs(end["pitch_deg"]) < 5   # standing
    # and it went forward: 8.6 mm in these 3 s since the cart-table hip starts at rest (> 10 mm
    # before, when it left standing at 106 mm/s sideways); the travel targets are the robustness set's
    assert end["torso_x_m"] - walk[0]["torso_x_m"] > 0.005


def test_sitl_physics_stands_5_s(tmp_path):
    """Torque on and nothing else for 5 s after the stand releases the robot: it stays up and level."""
    script = "\n".join(l for l in sitl.walk_script(quit_us=5_500_000).splitlines() if "START" not in l
                       and not l.startswith("1500000")) + "\n"
    out = sitl.run_script(script, physics=f"{BRIDGE_CMD} --trace {tmp_path / 't.csv'}", speed=0)
    logs, events = _logs(out)
    assert logs == [] and events == ["BOOT"]
    tr = _trace(tmp_path / "t.csv")
    free = [r for r in tr if not r["on_stand"]]
    assert free[-1]["time_s"] - free[0]["time_s"] >= 5.0
    z = [r["torso_z_m"] for r in free]
    assert min(z) > 0.20 and max(z) - min(z) < 0.01
    assert max(max(abs(r["roll_deg"]), abs(r["pitch_deg"])) for r in free) < 8.0
    assert abs(free[-1]["torso_x_m"]) < 0.03 and abs(free[-1]["torso_y_m"]) < 0.03   # no walking off


def test_kinematic_sitl_with_model_clock_is_deterministic():
    """--clock model without physics: the kinematic SITL's output is the same at speed 0 and 3."""
    script = sitl.walk_script(steps=2, start_us=600_000, quit_us=4_000_000)
    a = sitl.run_script(script, speed=0)
    b = sitl.run_script(script, speed=3)
    assert a == b
    logs, events = _logs(a)
    assert len(logs) == 240 and "WALK_DONE" in events


def test_sitl_pty_with_physics_reports_the_torso(tmp_path):
    """`marcha sitl --physics`'s process over its pty: HELLO works and the `world` control line
    gives the physics' torso pose."""
    import time
    with sitl.Sitl(eeprom=tmp_path / "e.bin", speed=1.0, physics=True) as s:
        assert s.client().hello()["protocol_version"] >= 1
        time.sleep(0.3)
        w = s.world()
    assert w is not None and w["frame"] > 100
    assert 0.2 < w["torso_m"][2] < 0.23 and abs(w["rpy_deg"][0]) < 1.0


def test_bridge_bench_prints_its_cost():
    lines = []
    us = bridge.bench(200, echo=lines.append)
    assert us > 0 and len(lines) == 1
    assert lines[0].startswith("lockstep bridge: 200 frames of 1 ms, ") and "x real time" in lines[0]


def test_cli_walk_port_sitl_physics(tmp_path):
    """`marcha walk --port sitl --physics`: the walk runs on the physics world, the log says that
    LOG.cycles are the model clock's simulated cycles, and no environment is changed."""
    from click.testing import CliRunner
    from marcha.cli import main
    from marcha.device.logs import read_log
    log = tmp_path / "walk.csv"
    env = {"MARCHA_SITL_SPEED": "3", "MARCHA_SITL_EEPROM": str(tmp_path / "e.bin")}
    r = CliRunner(env=env).invoke(main, ["walk", "--port", "sitl", "--physics", "--steps", "2", "--log", str(log)])
    assert r.exit_code == 0, r.output
    assert "walk done: 240 records, 0 plan(s) late" in r.output
    wl = read_log(log)
    assert wl.meta["cycles_unit"] == "simulated CPU cycles (72 MHz, SITL --clock model)"
    assert wl.meta["budget_cycles"] == "900000"                  # 12.5 ms instants x 72 cycles per us
    assert "MARCHA_SITL_PHYSICS" not in os.environ
