"""The servos' compliance parameters ([app] servo_margin, servo_slope, servo_punch of data/protocol.toml):
validation, their defaults, and their effect in the physics world (docs/physics.md, docs/firmware.md)."""
import json

import numpy as np
import pytest
from click.testing import CliRunner

from marcha.cli import main
from marcha.gait.paramfile import app_param_specs, check_app_table
from marcha.gait.params import ParamError
from marcha.physics import Variant, World
from marcha.physics.servo import load_servo_params

STEPS = [2, 4, 8, 16, 32, 64, 128]


def test_defaults_are_the_factory_margin_and_punch_and_one_slope_step_stiffer():
    spec = {a["name"]: a for a in app_param_specs()}
    fac = load_servo_params().factory
    assert spec["servo_margin"]["default"] == fac["cw_compliance_margin"] == fac["ccw_compliance_margin"] == 1
    assert fac["cw_compliance_slope"] == fac["ccw_compliance_slope"] == 32
    # docs/physics.md "The defaults": one of the e-manual's steps stiffer than the factory slope
    assert STEPS.index(spec["servo_slope"]["default"]) == STEPS.index(32) - 1
    assert spec["servo_punch"]["default"] == fac["punch"] == 32
    assert spec["servo_slope"]["values"] == STEPS
    app = check_app_table({})
    assert (app["servo_margin"], app["servo_slope"], app["servo_punch"]) == (1, 16, 32)


@pytest.mark.parametrize("field,value,words", [
    ("servo_slope", 20, "2, 4, 8, 16, 32, 64, 128"),
    ("servo_slope", 256, "2, 4, 8, 16, 32, 64, 128"),
    ("servo_margin", 255, "0..254"),
    ("servo_punch", 1024, "0..1023"),
    ("servo_punch", -1, "0..1023"),
    ("servo_margin", 1.5, "whole number"),
])
def test_a_bad_value_names_the_field_and_what_is_allowed(field, value, words):
    with pytest.raises(ParamError) as e:
        check_app_table({field: value})
    assert e.value.field == field and e.value.group == "app"
    assert f"app.{field} = " in str(e.value) and words in str(e.value)


def test_every_slope_step_is_accepted_and_nothing_between():
    for v in range(0, 256):
        if v in STEPS:
            assert check_app_table({"servo_slope": v})["servo_slope"] == v
        else:
            with pytest.raises(ParamError):
                check_app_table({"servo_slope": v})


def _hip_roll_step(slope: int) -> tuple[int, int, int]:
    """Right hip roll goal +20 units from a stand: present positions before, after 50 and 300 ms."""
    pose = np.radians([0, 20, -40, 20, 0, 0, -20, 40, -20, 0])
    w = World(variant=Variant(compliance=(1, slope, 32)))
    assert int(w.servos.reg["cw_compliance_slope"][3]) == slope and int(w.servos.reg["punch"][9]) == 32
    w.reset_standing(pose)
    w.set_goals(w.joint_to_units(pose))
    w.step(500)
    p0 = w.servo_state(0)["present_position"]
    w.set_goal(0, p0 + 20)
    w.step(50)
    p50 = w.servo_state(0)["present_position"]
    w.step(250)
    return p0, p50, w.servo_state(0)["present_position"]


def test_physics_step_response_changes_with_the_slope():
    # both feet down: the closed chain through the other leg loads the servo, so it stops short of the
    # goal by an error that grows with the slope (torque per unit of error ~ 1 / slope)
    r = {s: _hip_roll_step(s) for s in (8, 32, 128)}
    assert r[8][0] == r[32][0] == r[128][0] == 512
    assert r[8][1] > r[32][1] + 3 > r[128][1] + 6          # after 50 ms: 529, 522, 514 units
    e300 = {s: 532 - r[s][2] for s in r}
    assert e300[8] < e300[32] < e300[128] and e300[128] >= 3 * e300[8]


def test_variant_refuses_registers_out_of_range():
    with pytest.raises(ValueError, match="compliance slope = 300 outside 0..254"):
        World(variant=Variant(compliance=(1, 300, 32)))
    with pytest.raises(ValueError, match="compliance punch"):
        Variant(compliance=(1, 32, 2000)).check()


def test_physics_play_takes_the_compliance_of_the_parameter_file(tmp_path):
    soft = tmp_path / "soft.toml"
    soft.write_text("[app]\nservo_slope = 128\nservo_punch = 0\n", encoding="utf-8")
    out = {}
    for name, path in (("default", None), ("soft", soft)):
        args = ["physics", "play", str(path or tmp_path / "none.toml"), "--source", "ik", "--no-gif", "--no-plots",
                "--out", str(tmp_path / name)]
        if path is None:
            (tmp_path / "none.toml").write_text("", encoding="utf-8")
        r = CliRunner().invoke(main, args)
        assert r.exit_code == 0, r.output
        out[name] = json.loads((tmp_path / name / "metrics.json").read_text(encoding="utf-8"))
    assert out["default"]["servo_compliance"] == {"margin": 1, "slope": 16, "punch": 32}
    assert out["soft"]["servo_compliance"] == {"margin": 1, "slope": 128, "punch": 0}
    assert "slope 128, punch 0" in (tmp_path / "soft" / "metrics.txt").read_text(encoding="utf-8")
    # four times softer servos sag and lag more
    assert out["soft"]["mean_deflection_deg"] > 2 * out["default"]["mean_deflection_deg"]
