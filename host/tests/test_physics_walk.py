"""Walk playback in physics: a 2-step walk, determinism, the firmware's tick goals, the CLI."""
import dataclasses
import json

import numpy as np
import pytest
from click.testing import CliRunner

from marcha.cli import plan as plan_cmd
from marcha.cli import main
from marcha.gait.paramfile import parse_param_tables
from marcha.optimize.walks import walk_joints
from marcha.physics import walk
from marcha.physics import walk_figures
from marcha.physics.robustness import CASES, run_cases
from marcha.physics.variant import Variant
from marcha.physics.world import World

TWO = {"gait": {"k": 2}}


@pytest.fixture(scope="module")
def ps2():
    return parse_param_tables(TWO)[0]


@pytest.fixture(scope="module")
def ik2(ps2):
    return walk.trajectory(*walk_joints(ps2, "ik"), "ik")


@pytest.fixture(scope="module")
def played(ik2):
    return walk.play(ik2)


def test_two_step_ik_walk_ends_standing(played, ik2):
    m = walk_figures.metrics(played)
    assert not m["fell"] and m["fell_at_s"] is None
    assert m["planned_forward_mm"] == pytest.approx(ik2.hip[-1, 0] - ik2.hip[0, 0])
    # it walks forward (the 2-step walk plans 30 mm) and stays upright and on course
    assert 0.5 * m["planned_forward_mm"] < m["forward_mm"] < 1.5 * m["planned_forward_mm"]
    assert m["max_roll_deg"] < 10 and m["max_pitch_deg"] < 10 and abs(m["heading_change_deg"]) < 5
    assert m["peak_torque_nm"] < 1.8
    # the end: both soles loaded, the CoP between them, the robot still
    r = played.rec
    assert (r["sole_n"][-1] > 2.0).all()
    assert abs(r["cop"][-1, 1]) < 30.0
    assert np.hypot(*(r["hip"][-1, :2] - r["hip"][-10, :2])) < 1.0
    # figures are finite where defined
    for k in ("cop_err_mean_mm", "cop_err_max_mm", "swing_planned_mm", "swing_lift_mm", "max_slip_mm"):
        assert np.isfinite(m[k]), k
    assert m["swing_planned_mm"] == pytest.approx(10.0)        # Ep
    # the IK's goals command the planned height; the servos deflect a little under load
    assert m["swing_commanded_mm"] == pytest.approx(10.0, abs=0.5)
    assert m["swing_lift_mm"] < m["swing_commanded_mm"]
    assert 0.0 < m["mean_deflection_deg"] < m["max_deflection_deg"] < 10.0


def test_playback_is_deterministic(ik2, played):
    again = walk.play(ik2)
    for k in ("hip", "cop", "torque", "sole"):
        assert np.array_equal(again.rec[k], played.rec[k], equal_nan=True), k
    assert walk_figures.metrics(again) == walk_figures.metrics(played)


def test_tick_goals_interpolate_between_instants_like_the_firmware(ik2):
    w = World()
    g = walk.tick_goals(ik2, w)
    dt = ik2.t[1] - ik2.t[0]                  # 12.5 ms instants, 10 ms ticks
    assert dt == pytest.approx(0.0125)
    assert len(g) == int(np.floor((ik2.t[-1] - ik2.t[0]) / 0.01 + 1e-9)) + 1
    k = 5                                      # t = 50 ms: instant 4 + 0/12.5 -> exactly instant 4
    assert list(g[k]) == list(w.joint_to_units(ik2.q[4]))
    k = 3                                      # t = 30 ms: instant 2 and 0.4 of the way to 3
    q = ik2.q[2] + 0.4 * (ik2.q[3] - ik2.q[2])
    assert list(g[k]) == list(w.joint_to_units(q))


def test_floor_cop_from_momentum_is_the_contact_forces_mean(ik2):
    w = World()
    g = walk.tick_goals(ik2, w)
    w.reset_standing(ik2.q[0], hip_xy=ik2.hip[0][:2])
    w.step(1)
    snap = w.momentum()
    worst = worst_f = 0.0
    for k in range(0, 200):
        w.set_goals(g[k])
        w.begin_average()
        w._accumulate()                        # forces of the state the snapshot was taken at
        w.step(9)
        a = w.end_average()
        w.step(1)
        s2 = w.momentum()
        cop, fz = w.floor_cop(snap, s2)
        snap = s2
        worst = max(worst, np.hypot(*(cop - a["cop_mm"])))
        worst_f = max(worst_f, abs(fz - a["normal_n"]))
    assert worst < 0.2 and worst_f < 0.01


def test_csv_of_marcha_plan_plays_and_a_wrong_grid_is_refused(tmp_path, ps2):
    ref, base, files = plan_cmd.plan(ps2.gait)
    p = tmp_path / "gait_reference.csv"
    p.write_bytes(files[plan_cmd.CSV_NAME])
    tr = walk.read_csv(p, ps2.gait)
    assert tr.q.shape == (len(ref), 10)
    assert np.degrees(tr.q) == pytest.approx(np.degrees(np.concatenate([ref.q_right, ref.q_left], 1)), abs=1e-4)
    with pytest.raises(walk.WalkError, match="time grid .* is not the gait reference's"):
        walk.read_csv(p)                       # the defaults' 6-step reference
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,hip_x_mm\n0,1\n0.1,2\n")
    with pytest.raises(walk.WalkError, match="no joint columns"):
        walk.read_csv(bad)


def test_robustness_cases_in_a_pool_match_the_serial_run(ik2):
    cases = (CASES[0], CASES[7])               # nominal, latency 10 ms
    assert cases[1] == Variant("latency 10 ms", latency_s=0.010)
    pooled = run_cases(ik2, cases, jobs=2, progress=False)
    serial = run_cases(ik2, cases, jobs=1, progress=False)
    assert pooled == serial
    assert [r["case"] for r in pooled] == ["nominal", "latency 10 ms"]
    assert pooled[0] != pooled[1]
    assert len(CASES) == 9 and CASES[-1].latency_s == 0.010 and CASES[-1].slope_factor == 2.0


def test_cli_play_writes_metrics_plots_and_gif(tmp_path, ik2):
    pf = tmp_path / "two.toml"
    pf.write_text("[gait]\nk = 2\n")
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["physics", "play", str(pf), "--source", "ik", "--out", str(out), "--fps", "5"])
    assert r.exit_code == 0, r.output
    assert "did not fall" in r.output and "forward travel" in r.output
    for f in ("metrics.txt", "metrics.json", "cop_floor.png", "torso_angles.png", "swing_height.png", "walk.gif"):
        assert (out / f).stat().st_size > 100, f
    m = json.loads((out / "metrics.json").read_text())
    assert m["fell"] is False and m["case"] == "nominal"
    # the played trajectory's figures beside the physics ones (k 2: 185 samples, 3 windows of 1 s, 300 ticks)
    assert "played trajectory" in r.output and m["played"]["ticks"] == 300
    assert 0.0 < m["played"]["zmp_mean_mm"] < 100.0 and 0.0 < m["played"]["inside_pct"] <= 100.0
    import imageio.v3 as iio
    frames = iio.imread(out / "walk.gif", index=None)
    assert frames.shape[1:] == (240, 320, 3)
    assert len(frames) == pytest.approx((walk.SETTLE_S + ik2.duration_s + walk.END_S) * 5, abs=1.5)  # at 5 fps
    assert frames[0].std() > 5                  # not a blank image


def test_cli_errors_are_one_line_and_name_the_problem(tmp_path):
    run = lambda *a: CliRunner().invoke(main, ["physics", *a])
    r = run("play", str(tmp_path / "nope.csv"))
    assert r.exit_code == 1 and "no such file" in r.output
    pf = tmp_path / "bad.toml"
    pf.write_text("[gait]\nk = 1\n")
    r = run("play", str(pf))
    assert r.exit_code == 1 and "k" in r.output and "2..200" in r.output
    r = run("play", str(tmp_path / "bad.toml"), "--case", "windy")
    assert r.exit_code != 0
    good = tmp_path / "two.toml"
    good.write_text("[gait]\nk = 2\n")
    r = run("play", str(good), "--source", "ik", "--case", "windy", "--no-gif", "--no-plots", "--out", str(tmp_path))
    assert r.exit_code == 1 and "--case 'windy': one of 'nominal'" in r.output


def test_a_fall_is_detected_timed_and_ends_the_playback(ik2):
    # servos twenty times softer than the factory compliance: the robot sags and tips over
    pb = walk.play(ik2, Variant("soft", slope_factor=20.0))
    m = walk_figures.metrics(pb)
    assert m["fell"] and 0.0 < m["fell_at_s"] < ik2.duration_s
    assert m["fell_after_steps"] == 0                     # before the first step was done
    assert len(pb.rec["t"]) < 50 + len(walk.tick_goals(ik2, World()))   # stopped at the fall
    last = pb.rec["rpy"][-1]
    assert max(abs(np.degrees(last[:2]))) > 45.0 or pb.rec["other"][-1]
    assert "at " in walk_figures.markdown_table([m]).splitlines()[2]


def test_cli_robustness_prints_the_played_figures(tmp_path):
    pf = tmp_path / "two.toml"
    pf.write_text("[gait]\nk = 2\n")
    r = CliRunner().invoke(main, ["physics", "robustness", str(pf), "--playback", "--cases", "classic", "--source", "ik",
                                  "--out", str(tmp_path / "o")])
    assert r.exit_code == 0, r.output
    assert "played trajectory" in r.output and "of 300 servo ticks" in r.output
    assert (tmp_path / "o" / "robustness.csv").stat().st_size > 100
