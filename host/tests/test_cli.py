from click.testing import CliRunner

from marcha import __version__
from marcha.cli import main


def test_help_and_version():
    r = CliRunner().invoke(main, ["--help"])
    assert r.exit_code == 0 and "pose" in r.output
    r = CliRunner().invoke(main, ["--version"])
    assert r.exit_code == 0 and __version__ in r.output


def test_pose_prints_standing_pose_and_com():
    r = CliRunner().invoke(main, ["pose"])
    assert r.exit_code == 0, r.output
    assert "total mass 1513.7 g" in r.output
    # hip at 222.76 mm above the floor, CoM 50.78 mm below it
    assert "(   -5.31,     0.00,   171.97) mm" in r.output.replace("-0.00", " 0.00")


def test_pose_rejects_out_of_range_joint_with_field_and_range():
    r = CliRunner().invoke(main, ["pose", "--q", "0,0,10,0,0"])
    assert r.exit_code != 0
    assert "q3 (knee) = 10.0 deg is outside -130.0..0.0 deg" in r.output
