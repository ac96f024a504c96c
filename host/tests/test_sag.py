"""The sag feed-forward (marcha.optimize.sag): the compliance law's inverse, the static joint torques,
and the goals `marcha optimize` and `marcha physics play` use (docs/physics.md)."""
import csv
import json

import numpy as np
import pytest
from click.testing import CliRunner

from marcha.cli import main
from marcha.device.protocol import PROTOCOL
from marcha.gait import reference as gait
from marcha.gait.params import default_params
from marcha.model import kinematics as kin
from marcha.model.robot import ROBOT
from marcha.optimize import sag
from marcha.physics.servo import ServoBank


@pytest.mark.parametrize("margin,slope,punch", [(1, 32, 32), (0, 8, 0), (3, 128, 100), (2, 2, 1023)])
def test_the_inverse_law_gives_the_duty_back_through_the_servo_model(margin, slope, punch):
    c = sag.Compliance(margin=margin, slope=slope, punch=punch)
    bank = ServoBank(n=1)
    for name, v in (("cw_compliance_margin", margin), ("ccw_compliance_margin", margin),
                    ("cw_compliance_slope", slope), ("ccw_compliance_slope", slope), ("punch", punch),
                    ("torque_enable", 1)):
        bank.set_register(0, name, v)
    p = punch / 1023.0
    d = np.concatenate([-np.linspace(p + 1e-3, 1.0, 40), np.linspace(p + 1e-3, 1.0, 40)]) if p < 1 else np.array([1.0])
    e = sag.error_units(d, c)
    got = bank.law(e[None, :] + 1e-9 * np.sign(e))[0]
    assert np.allclose(got, np.where(np.abs(d) >= 1.0, np.sign(d), d), atol=1e-6)
    assert sag.error_units(0.0, c) == 0.0
    if punch:                       # inside the punch: linear up to the margin
        assert sag.error_units(p / 2, c) == pytest.approx(margin / 2)
    assert c.stiffness_nm_per_unit == pytest.approx(1.8 * (1023 - punch) / 1023 / slope)


def test_leg_torques_are_the_jacobian_transpose_of_gravity_and_the_floor_force():
    """tau_j = sum_b m_b g dz_b/dq_j - dsole/dq_j . F (virtual work), by finite differences of the model."""
    q = np.radians([4.0, 25.0, -50.0, 22.0, -3.0])
    hip = np.array([5.0, -30.0, 205.0])
    force = np.array([1.5, -2.0, 14.8])             # N at the sole point
    g = ROBOT.g_mm_s2 / 1000.0
    for side in kin.SIDES:
        qq = q if side == kin.RIGHT else q * np.array([-1, 1, 1, 1, -1])
        cop = kin.sole_point(side, qq, hip)
        tau = sag.leg_torques(side, qq, hip, (cop, force))
        m = np.array([lk.mass_g for lk in ROBOT.links]) / 1000.0
        h = 1e-6
        want = np.zeros(5)
        for j in range(5):
            dq = np.zeros(5)
            dq[j] = h

            def parts(x):
                cen = kin.link_centres(x, x, hip)[1 + 5 * side:6 + 5 * side]
                return cen[:, 2], kin.sole_point(side, x, hip)
            (z1, s1), (z0, s0) = parts(qq + dq), parts(qq - dq)
            want[j] = (m * g * (z1 - z0)).sum() / (2 * h) / 1000.0 - ((s1 - s0) / (2 * h) / 1000.0) @ force
        assert np.allclose(tau, want, atol=1e-6), (side, tau, want)


def test_single_support_loads_the_support_leg_and_the_offsets_are_torque_over_stiffness():
    ps = default_params()
    ref = gait.reference(ps.gait)
    q = np.concatenate([ref.q_right, ref.q_left], 1)
    tau = sag.planned_torques(q, ref.hip, ref.support)
    right = ref.support == gait.SUPPORT_RIGHT
    # the support leg's knee carries far more than the swing leg's
    assert np.abs(tau[right, 2]).mean() > 3 * np.abs(tau[right, 7]).mean()
    c = sag.compliance_of({})
    off = sag.compensation(q, ref.hip, ref.support, c)
    i = int(np.argmax(np.abs(tau[:, 2])))
    d = tau[i, 2] / 1.8
    assert np.degrees(off[i, 2]) == pytest.approx(np.sign(d) * (1 + 32 * (abs(d) - 32 / 1023) / (991 / 1023)) * 300 / 1023)
    # half the gain, half the offset; sag_ff 0 leaves the plan alone
    assert np.allclose(sag.compensate(ref, q, ref.hip, {"sag_ff": 50}) - q, off / 2)
    assert np.array_equal(sag.compensate(ref, q, ref.hip, {"sag_ff": 0}), q)
    # softer servos (slope 64) need about twice the offset beyond the margin
    soft = sag.compensation(q, ref.hip, ref.support, sag.compliance_of({"servo_slope": 64}))
    big = np.abs(off) > np.radians(2.0)
    assert big.any() and np.all(np.abs(soft[big]) > 1.7 * np.abs(off[big]))


def _metrics(tmp_path, name, text):
    p = tmp_path / f"{name}.toml"
    p.write_text(text, encoding="utf-8")
    r = CliRunner().invoke(main, ["physics", "play", str(p), "--source", "ik", "--no-gif", "--no-plots",
                                  "--out", str(tmp_path / name)])
    assert r.exit_code == 0, r.output
    return json.loads((tmp_path / name / "metrics.json").read_text(encoding="utf-8"))


def test_feed_forward_brings_the_physics_walk_closer_to_the_plan(tmp_path):
    # on the former defaults (the ZMP at the footprint's centre, 2 deg limit), sag_ff 0 / 100
    off = _metrics(tmp_path, "off", "[gait]\nZy = 0.0\nZx = 0.0\n[ga]\nmax_step = 2.0\n[app]\nservo_slope = 32\nsag_ff = 0\nsag_fb = 0\n")
    on = _metrics(tmp_path, "on", "[gait]\nZy = 0.0\nZx = 0.0\n[ga]\nmax_step = 2.0\n[app]\nservo_slope = 32\nsag_ff = 100\nsag_fb = 0\n")
    assert off["fell_at_s"] is None and on["fell_at_s"] is None
    assert off["swing_lift_mm"] < 6.0 < 8.5 < on["swing_lift_mm"]                 # of 10 mm planned
    assert on["forward_mm"] > off["forward_mm"] + 10.0
    assert on["cop_err_mean_mm"] < 0.7 * off["cop_err_mean_mm"]


def _csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


def test_optimize_writes_the_goals_with_the_feed_forward(tmp_path):
    out = {}
    for name, text in (("off", "[app]\nservo_slope = 32\nsag_ff = 0\nsag_fb = 0\n"), ("on", "[app]\nservo_slope = 32\nsag_ff = 100\nsag_fb = 0\n")):
        p = tmp_path / f"{name}.toml"
        p.write_text(text, encoding="utf-8")
        r = CliRunner().invoke(main, ["optimize", "--params", str(p), "--out", str(tmp_path / name), "--no-plots"])
        assert r.exit_code == 0, r.output
        out[name] = _csv(tmp_path / name / "optimized.csv")
        assert ("sag feed-forward 100 %" in r.output) == (name == "on")
    cols, a = out["off"]
    _, b = out["on"]
    jc = [i for i, c in enumerate(cols) if "_q" in c]
    assert len(jc) == 10
    assert np.array_equal(a[:, :4], b[:, :4])                                  # time and hips: the plan
    ps = default_params()
    ref = gait.reference(ps.gait)
    q = np.radians(a[:, jc])
    want = np.degrees(sag.compensate(ref, q, a[:, 1:4], {"sag_ff": 100, "servo_slope": 32}))
    assert np.allclose(b[:, jc], want, atol=2e-3)                              # the CSV's 3 decimals
    assert np.abs(b[:, jc] - a[:, jc]).max() > 1.0                              # deg


def _sitl_physics_walk(tmp_path, name: str, app: str) -> tuple[float, float, str]:
    """`marcha demo --physics` (the firmware in SITL on the physics world) with an [app] table: the
    torso's x and height at the end (mm) and the output."""
    import re
    p = tmp_path / f"{name}.toml"
    p.write_text(f"[gait]\nZy = 0.0\nZx = 0.0\n[ga]\nmax_step = 2.0\n[app]\nsag_fb = 0\n{app}\n", encoding="utf-8")   # the former defaults' gait and [ga]
    env = {"MARCHA_SITL_EEPROM": str(tmp_path / f"{name}.bin")}
    r = CliRunner(env=env).invoke(main, ["demo", "--physics", "--params", str(p), "--steps", "4",
                                         "--out", str(tmp_path / name)])
    assert r.exit_code == 0, r.output
    assert "0 plan(s) late" in r.output
    m = re.search(r"physics world at [0-9.]+ s: torso at x (-?[0-9.]+) mm, y -?[0-9.]+ mm, height ([0-9.]+) mm", r.output)
    assert m, r.output
    return float(m.group(1)), float(m.group(2)), r.output


def test_firmware_compliance_and_feed_forward_reach_the_physics_world(tmp_path):
    """End to end: the SITL's firmware writes the parameter file's compliance at torque-on and plans
    with its sag_ff; the physics world behind lib/dxl_sim walks accordingly (4 steps: the hip's
    planned travel is 90 mm)."""
    walks = {name: _sitl_physics_walk(tmp_path, name, app) for name, app in (
        ("plain", "servo_slope = 32\nsag_ff = 0"), ("ff", "servo_slope = 32\nsag_ff = 100"), ("soft", "servo_slope = 64\nsag_ff = 0"),
        ("soft_ff", "servo_slope = 64\nsag_ff = 100"))}
    assert f"[app] {len(PROTOCOL.app_params)} values uploaded and verified" in walks["ff"][2]
    x = {k: v[0] for k, v in walks.items()}
    assert all(v[1] > 200.0 for v in walks.values())          # standing at the end (hip ~212 mm)
    assert x["soft"] < x["plain"] - 3.0                        # servos half as stiff: a shorter walk
    # the feed-forward: nearer the planned 90 mm (the played-consistent defaults: 85.0 -> 92.9 mm)
    assert x["ff"] > x["plain"] + 4.0 and abs(x["ff"] - 90.0) < abs(x["plain"] - 90.0) + 1.0 and abs(x["ff"] - 90.0) < 8.0
    assert x["soft_ff"] > x["soft"] + 10.0                     # the feed-forward follows the registers
