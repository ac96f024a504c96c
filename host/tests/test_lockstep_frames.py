"""The lockstep interface's frames (marcha.physics.lockstep, firmware/sitl/lockstep.h): the command
and state codec, the decoders' refusals of bad, inconsistent and random frames with a reason, and
the handshake. The server and the SITL speaking it: test_sitl_physics.py.
"""
from __future__ import annotations

import math
import os
import zlib

import pytest

from marcha.physics import lockstep as B


def commands(n=10, **over):
    """The command block of n servos (IDs 9..): torque on, goal 600, compliance margin 1, slope 32;
    fields replaced by over."""
    s = {"id": 9, "torque_enable": 1, "goal": 600, "moving_speed": 0, "torque_limit": 1023, "punch": 32,
         "cw_compliance_margin": 1, "ccw_compliance_margin": 1, "cw_compliance_slope": 32, "ccw_compliance_slope": 32}
    s.update(over)
    return [dict(s, id=9 + i) for i in range(n)]


CMD_BYTES, STATE_BYTES = 20 + 14 * 10 + 8 + 4, 20 + 8 * 10 + 24 + 30 + 60 + 4      # 172, 218 (version 2)
FW_SENSORS = {"pwr_mgmt_1": 0x01, "smplrt_div": 0, "config": 3, "gyro_config": 0x08, "accel_config": 0x08,
              "imu_flags": 1, "adc_bits": 12, "adc_averaging": 4}
ONE = {"present_position": 512, "present_speed": 1030, "present_load": 20, "voltage_dv": 120, "temperature_c": 40}
TRUTH = {"foot_n": [7.25, 0.05], "cop_mm": [(12.5, -35.25), None], "com_mm": (1.5, -2.5, 171.25),
         "com_vel_mm_s": (10.0, -3.0, 0.5), "omega_rad_s": (0.01, -0.02, 0.0)}


# ---------------------------------------------------------------- codec
def test_command_round_trip_and_sizes():
    buf = B.encode_command(7, 7000, 1000, commands(), FW_SENSORS)
    assert len(buf) == B.cmd_size(10) == CMD_BYTES == 172
    c = B.decode_command(buf, 10, 1000, frame=7)
    assert c.frame == 7 and c.time_us == 7000 and c.servos[3]["id"] == 12 and c.servos[0]["goal"] == 600
    assert c.sensors == FW_SENSORS
    # without a sensor block the chip's power-on registers (asleep), present, the ADC at 12 bits / 4
    assert B.decode_command(B.encode_command(0, 0, 1000, commands()), 10, 1000).sensors == B.POWER_ON_SENSORS
    st = B.encode_state(7, 8000, [ONE] * 10, body=(0.01, -0.002, 0.21, 0.01, -0.02, 0.5),
                        imu=(1, -2, 8192, -3920, 32767, -32768, 0), adc=(0, 1, 2, 3, 4, 5, 4094, 4095), truth=TRUTH)
    assert len(st) == B.state_size(10) == STATE_BYTES == 218
    d = B.decode_state(st, 10, 7, 8000)
    assert d["servos"][9]["present_position"] == 512
    assert d["body"][2] == pytest.approx(0.21, abs=1e-6) and d["body"][5] == pytest.approx(0.5, abs=1e-6)
    assert d["imu"] == (1, -2, 8192, -3920, 32767, -32768, 0) and d["adc"] == (0, 1, 2, 3, 4, 5, 4094, 4095)
    t = d["truth"]
    assert (t["right_force_mn"], t["right_cop_x_um"], t["right_cop_y_um"]) == (7250, 12500, -35250)
    assert t["right_loaded"] and not t["left_loaded"]
    assert (t["left_force_mn"], t["left_cop_x_um"], t["left_cop_y_um"]) == (50, 0, 0)   # under 0.1 N: no CoP
    assert (t["com_z_um"], t["com_vx_um_s"]) == (171250, 10000)
    assert t["omega_y_udeg_s"] == round(math.degrees(-0.02) * 1e6)
    # no body, no truth: flags clear, the blocks zero
    bare = B.decode_state(B.encode_state(7, 8000, [ONE] * 10), 10, 7, 8000)
    assert bare["body"] is None and bare["truth"] is None and bare["adc"] == (0,) * 8
    assert bare["servos"][0] == ONE


def test_a_foot_just_under_the_loaded_force_without_a_cop_is_sent_unloaded():
    """The world defines a foot's CoP from 0.1 N; a force just under it rounds to 100 mN: the encoder
    sends it as 99 mN with the flag clear (the contract's unloaded foot), which the decoder takes."""
    t = dict(TRUTH, foot_n=[0.09996, 0.1004], cop_mm=[None, (1.0, 2.0)])
    v, flags = B.truth_values(t)
    assert v[0] == B.LOADED_MN - 1 and v[1:3] == [0, 0] and not flags & B.FLAG_RIGHT_LOADED
    assert v[3] == 100 and flags & B.FLAG_LEFT_LOADED
    buf = B.encode_state_columns(3, 30000, [[ONE[f]] * 10 for f in B.STATE_FIELDS], truth=t)
    d = B.decode_state(buf, 10, 3, 30000)
    assert d["truth"]["right_force_mn"] == 99 and d["truth"]["left_force_mn"] == 100


@pytest.mark.parametrize("mutate, reason", [
    (lambda b: b[:-1], "bytes, expected 172"),                                 # short
    (lambda b: b + b"\x00", "bytes, expected 172"),                            # long
    (lambda b: b"", "0 bytes"),                                                # empty
    (lambda b: b"XXXX" + b[4:], "magic"),                                      # garbage magic
    (lambda b: b[:30] + bytes([b[30] ^ 0x40]) + b[31:], "CRC-32 mismatch"),     # one bit flipped
    (lambda b: b[:163] + bytes([b[163] ^ 0x01]) + b[164:], "CRC-32 mismatch"),  # a bit of the sensor block
    (lambda b: bytes(172), "magic"),                                           # zeros
    (lambda b: os.urandom(172), "magic"),                                      # noise
])
def test_decoder_rejects_bad_frames_with_a_reason(mutate, reason):
    good = B.encode_command(3, 3000, 1000, commands())
    with pytest.raises(B.LockstepError) as e:
        B.decode_command(mutate(good), 10, 1000, frame=3)
    assert reason in e.value.reason


def recrc(body: bytes) -> bytes:
    return body + zlib.crc32(body).to_bytes(4, "little")


@pytest.mark.parametrize("frame, time_us, servos, reason", [
    (4, 4000, commands(), "frame number 4, expected 3"),
    (3, 3001, commands(), "time_us 3001 is not frame x step_us = 3000"),
    (3, 3000, commands(goal=1024), "servo 0 goal 1024 outside 0..1023"),
    (3, 3000, commands(torque_enable=2), "torque_enable 2 outside 0..1"),
    (3, 3000, commands(torque_limit=2000), "torque_limit 2000 outside 0..1023"),
    (3, 3000, commands(9), "bytes, expected 172"),
])
def test_decoder_rejects_inconsistent_frames(frame, time_us, servos, reason):
    with pytest.raises(B.LockstepError) as e:
        B.decode_command(B.encode_command(frame, time_us, 1000, servos), 10, 1000, frame=3)
    assert reason in e.value.reason
    bad_flags = recrc(B.encode_command(3, 3000, 1000, commands())[:17] + b"\x80" + B.encode_command(3, 3000, 1000, commands())[18:-4])
    with pytest.raises(B.LockstepError, match="flags 0x80"):
        B.decode_command(bad_flags, 10, 1000, frame=3)


@pytest.mark.parametrize("field, value, reason", [
    ("pwr_mgmt_1", 0x81, "pwr_mgmt_1 0x81: bits 0x90 must be 0 (DEVICE_RESET is done by the register file)"),
    ("pwr_mgmt_1", 0x11, "pwr_mgmt_1 0x11: bits 0x90 must be 0"),
    ("config", 0x43, "config 0x43: bits 0xC0 must be 0"),
    ("gyro_config", 0x09, "gyro_config 0x09: bits 0x07 must be 0"),
    ("accel_config", 0x0C, "accel_config 0x0C: bits 0x07 must be 0"),
    ("imu_flags", 0x03, "imu_flags 0x03: bits 0xFE must be 0"),
    ("adc_bits", 11, "adc_bits 11: one of 8, 10, 12, 16"),
    ("adc_averaging", 0, "adc_averaging 0: one of 1, 4, 8, 16, 32"),
    ("adc_averaging", 64, "adc_averaging 64: one of 1, 4, 8, 16, 32"),
])
def test_decoder_checks_every_sensor_field(field, value, reason):
    buf = B.encode_command(3, 3000, 1000, commands(), dict(FW_SENSORS, **{field: value}))
    with pytest.raises(B.LockstepError) as e:
        B.decode_command(buf, 10, 1000, frame=3)
    assert reason in e.value.reason
    # the legal values of the same fields pass: every CLKSEL, sleep, cycle, self-test bits, EXT_SYNC_SET
    for ok in ({"pwr_mgmt_1": 0x6F}, {"config": 0x3F}, {"gyro_config": 0xF8}, {"accel_config": 0xF8},
               {"imu_flags": 0}, {"adc_bits": 16, "adc_averaging": 32}, {"smplrt_div": 255}):
        B.decode_command(B.encode_command(3, 3000, 1000, commands(), dict(FW_SENSORS, **ok)), 10, 1000, frame=3)


def state_frame(flags_fix=None, **over) -> bytes:
    """A good state frame re-encoded with fields replaced (offsets of version 2, 10 servos)."""
    import struct
    b = bytearray(B.encode_state(7, 8000, [ONE] * 10, body=(0, 0, 0.2, 0, 0, 0), imu=(0,) * 7,
                                 adc=(100,) * 8, truth=TRUTH))
    sensors_at, truth_at = 20 + 80 + 24, 20 + 80 + 24 + 30
    for k, v in over.items():
        if k == "flags":
            b[17] = v
        elif k == "reserved":
            struct.pack_into("<H", b, 18, v)
        elif k.startswith("adc"):
            struct.pack_into("<H", b, sensors_at + 14 + 2 * int(k[3:]), v)
        elif k.startswith("torso"):
            struct.pack_into("<i", b, 20 + 80 + 4 * int(k[5:]), v)
        else:
            struct.pack_into("<i", b, truth_at + 4 * B.TRUTH_FIELDS.index(k), v)
    return recrc(bytes(b[:-4]))


@pytest.mark.parametrize("over, reason", [
    ({"adc3": 4096}, "adc channel 3 4096 outside 0..4095 (adc_bits 12)"),
    ({"flags": 0x1F}, "only flag bits 0..3"),
    ({"reserved": 1}, "reserved 1"),
    ({"flags": 0x06, "torso0": 5}, "body: flag bit 0 clear"),
    ({"right_force_mn": -1}, "right_force_mn -1 outside 0..1000000"),
    ({"right_force_mn": 50}, "right foot loaded (flag) with 50 mN < 100"),
    ({"left_force_mn": 2000}, "left foot: flag clear needs force < 100 mN and CoP 0"),
    ({"left_cop_x_um": 3}, "left foot: flag clear needs force < 100 mN and CoP 0"),
    ({"right_cop_y_um": 100_000_001}, "right_cop_y_um 100000001 outside"),
    ({"com_z_um": -100_000_001}, "com_z_um -100000001 outside"),
    ({"com_vy_um_s": 100_000_001}, "com_vy_um_s 100000001 outside"),
    ({"omega_x_udeg_s": 2_000_000_001}, "omega_x_udeg_s 2000000001 outside"),
    ({"flags": 0x01, "right_force_mn": 0, "right_cop_x_um": 0, "right_cop_y_um": 0}, "truth block: flag bit 1 clear"),
])
def test_state_decoder_checks_the_sensor_and_truth_blocks(over, reason):
    with pytest.raises(B.LockstepError) as e:
        B.decode_state(state_frame(**over), 10, 7, 8000)
    assert reason in e.value.reason
    B.decode_state(state_frame(), 10, 7, 8000)                        # the frame itself is good
    B.decode_state(state_frame(adc3=4096), 10, 7, 8000, adc_bits=16)  # a count of 16 bits


def test_decoder_fuzz_is_bounded():
    """10,000 random mutations of a good frame: each is accepted or refused with a LockstepError."""
    import random
    rng = random.Random(13)
    good = bytearray(B.encode_command(0, 0, 1000, commands()))
    refused = 0
    for _ in range(10_000):
        b = bytearray(good)
        for _ in range(rng.randint(1, 4)):
            b[rng.randrange(len(b))] = rng.randrange(256)
        if rng.random() < 0.2:
            b = b[: rng.randrange(len(b))]
        try:
            B.decode_command(bytes(b), 10, 1000, frame=0)
        except B.LockstepError as e:
            assert e.reason
            refused += 1
    assert refused >= 9_900        # a random change passes the CRC-32 about once in 4e9


def test_state_decoder_fuzz_is_bounded():
    import random
    rng = random.Random(17)
    good = bytearray(state_frame())
    refused = 0
    for _ in range(5_000):
        b = bytearray(good)
        for _ in range(rng.randint(1, 4)):
            b[rng.randrange(len(b))] = rng.randrange(256)
        try:
            B.decode_state(recrc(bytes(b[:-4])) if rng.random() < 0.5 else bytes(b), 10, 7, 8000)
        except B.LockstepError as e:
            assert e.reason
            refused += 1
    assert refused > 2_500


def test_handshake_and_version_mismatch():
    assert B.VERSION == 2
    assert B.parse_handshake(B.handshake_line(10, 1000)) == (10, 1000)
    for line, reason in [(B.handshake_line(10, 1000, version=1),
                          "version 1 not supported (this server speaks version 2) (no sensor fields: rebuild the SITL)"),
                         (B.handshake_line(10, 1000, version=3), "version 3 not supported (this server speaks version 2)"),
                         (b"HELLO 1 servos=10 step_us=1000\n", "handshake must be"),
                         (b"MARCHA-LOCKSTEP 2 servos=99 step_us=1000\n", "servos=99 outside 1..32"),
                         (b"\xff\xfe garbage\n", "not ASCII"),
                         (b"", "handshake must be")]:
        with pytest.raises(B.LockstepError) as e:
            B.parse_handshake(line)
        assert reason in e.value.reason
    with pytest.raises(B.LockstepError, match="refused: version 2 not supported"):
        B.parse_handshake_answer(b"MARCHA-LOCKSTEP 1 error version 2 not supported\n")
    with pytest.raises(B.LockstepError, match="the physics speaks version 1, this client version 2"):
        B.parse_handshake_answer(b"MARCHA-LOCKSTEP 1 ok other-sim\n")
