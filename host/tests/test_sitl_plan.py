"""The firmware's walk in SITL physics against marcha.optimize's plan (docs/physics.md, "The firmware's
walk against the Python plan"): the goals the SITL sends (marcha.physics.bridge --goals) are the plan's
at the same ticks, the robot stands in the plan's first pose and walks straight."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from marcha.device import sitl
from marcha.gait.paramfile import defaults_param_file
from marcha.physics import compare

BRIDGE_CMD = f"{sys.executable} -m marcha.physics.bridge"
STEPS = 4


def _header(n: int) -> str:
    return ",".join(["time_us", "on_stand"] + [f"{f}{j}" for f in compare.FIELDS for j in range(n)])


def _row(t_us: int, stand: int, goals, torque: int) -> str:
    n = len(goals)
    regs = list(goals) + [torque] * n + [32] * n + [1] * n + [32] * n + [0] * n + [1023] * n
    return ",".join(str(v) for v in [t_us, stand] + regs)


def test_goal_trace_is_cut_into_stand_and_walk_and_held_against_a_plan(tmp_path):
    p = tmp_path / "g.csv"
    stand = [500, 600]
    walk = [[501, 601], [503, 600], [505, 598]]
    p.write_text("\n".join([_header(2), _row(0, 1, [512, 512], 0), _row(100_000, 1, stand, 1)]
                           + [_row(250_000 + 10_000 * k, 0, g, 1) for k, g in enumerate(walk)]) + "\n")
    tr = compare.read_goals(p)
    assert compare.stand_row(tr) == 1
    start, got = compare.walk_goals(tr, 5)
    assert start == 250_000
    assert got.tolist() == walk + [walk[-1]] * 2            # held after the last change
    plan = np.array([[500, 601], [503, 601], [505, 598], [505, 598], [505, 598]])
    c = compare.compare(tr, plan)
    assert c["stand_diff"] == [0, -1]
    assert c["max_abs"] == [1, 1] and c["worst_tick"] in (0, 1)
    assert c["diff"][:, 0].tolist() == [1, 0, 0, 0, 0]
    lines = compare.format_compare(c)
    assert "stand - plan: 0 -1" in lines[1] and "max |diff|  1 1" in lines[3]


def test_goal_trace_errors_name_the_problem(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("time_us,goal0\n0,512\n")
    with pytest.raises(compare.GoalTraceError, match="header"):
        compare.read_goals(p)
    p.write_text("\n".join([_header(1), _row(0, 1, [512], 0)]) + "\n")
    with pytest.raises(compare.GoalTraceError, match="never stood"):
        compare.stand_row(compare.read_goals(p))
    p.write_text("\n".join([_header(1), _row(0, 1, [512], 1), _row(5, 1, [512], 1)]) + "\n")
    with pytest.raises(compare.GoalTraceError, match="no walk"):
        compare.walk_goals(compare.read_goals(p))


@pytest.fixture(scope="module")
def walked(tmp_path_factory):
    """A scripted 4-step default walk in SITL physics, with the bridge's goal and torso traces."""
    d = tmp_path_factory.mktemp("sitl_plan")
    script = sitl.walk_script(steps=STEPS, start_us=1_000_000)
    sitl.run_script(script, physics=f"{BRIDGE_CMD} --trace {d / 'torso.csv'} --trace-every-ms 10 --goals {d / 'goals.csv'}",
                    speed=0)
    torso = np.genfromtxt(d / "torso.csv", delimiter=",", names=True)
    return compare.read_goals(d / "goals.csv"), torso


@pytest.fixture(scope="module")
def plan_goals():
    from marcha.cli.physics import plan_tick_goals
    return plan_tick_goals(defaults_param_file(), STEPS)[0]


def test_sitl_sends_the_plans_goals(walked, plan_goals):
    """Before the standing pose and the smoothing were fixed: the stand 17 units (5 deg) off the
    plan's first tick (the two legs' human curves), every tick up to 15 units off and 2.0..4.0
    units in the mean of each joint (the windowed fit's shift). Now the stand is the plan's first
    pose and every tick within 2 units (one unit: rounding of the two fixed/float computations)."""
    tr, _ = walked
    c = compare.compare(tr, plan_goals)
    assert c["ticks"] == len(plan_goals) > 400
    # the stand carries no sag feed-forward, the plan's first tick does ([app] sag_ff 100 by default:
    # up to 2 units at slope 16; 1 unit with sag_ff 0)
    assert max(abs(v) for v in c["stand_diff"]) <= 2, c["stand_diff"]
    assert max(c["max_abs"]) <= 2, c["max_abs"]
    assert max(c["mean_abs"]) <= 0.3, c["mean_abs"]


def test_sitl_physics_walk_goes_straight(walked):
    """The target: heading within 3 deg (over 20 steps). Before the fix this 4-step walk turned 11 deg
    (9.4 of them within 0.2 s of the release from the stand) and drifted 17 mm to the left."""
    _, tr = walked
    free = tr["on_stand"] == 0
    yaw, y = tr["yaw_deg"][free], tr["torso_y_m"][free] * 1000.0
    assert abs(yaw[-1]) <= 1.0, yaw[-1]
    assert np.abs(yaw).max() <= 1.5, np.abs(yaw).max()
    assert abs(y[-1]) <= 5.0, y[-1]
    assert tr["torso_x_m"][-1] * 1000.0 > 70.0          # it walked: 77 mm of the 90 mm planned


def test_replay_of_the_trace_is_the_sitls_walk(walked):
    """The replay (the same register frames, no SITL) gives the SITL's torso: the firmware's goals do
    not depend on what it senses at the defaults (sag_fb 0)."""
    tr, torso = walked
    a = compare.replay(tr, end_us=int(torso["time_s"][-1] * 1e6))
    n = min(len(a["time_s"]), len(torso["time_s"]))
    for k in ("torso_x_m", "torso_y_m", "torso_z_m"):
        assert np.abs(a[k][:n] - torso[k][:n]).max() < 1e-6, k
    assert np.abs(a["yaw_deg"][:n] - torso["yaw_deg"][:n]).max() < 1e-3


def test_cli_compare_prints_the_figures(walked, tmp_path):
    tr, _ = walked
    p = tmp_path / "g.csv"
    n = tr.goal.shape[1]
    rows = [_header(n)] + [",".join(str(v) for v in [int(tr.t_us[i]), int(tr.on_stand[i])]
                                    + [int(x) for f in compare.FIELDS for x in tr.regs[f][i]]) for i in range(len(tr.t_us))]
    p.write_text("\n".join(rows) + "\n")
    r = subprocess.run([sys.executable, "-m", "marcha.cli", "physics", "compare", str(p), "--steps", str(STEPS), "--no-replay"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "stand - plan:" in r.stdout and "max |diff|" in r.stdout
    bad = subprocess.run([sys.executable, "-m", "marcha.cli", "physics", "compare", str(tmp_path / "none.csv")],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode != 0 and "cannot read" in bad.stderr
