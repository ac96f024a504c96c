"""marcha search (issue 17): the space file's validation, the candidate decoding, the on-chip
planner proxy against bench-m4's figure, and a tiny search (2 generations x 3 candidates, walks of
2 steps, 2 cases): the same results in process, in a process pool, on a Dask LocalCluster, and after
an interruption and a resume."""
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from marcha.cli import main
from marcha.search import run as R
from marcha.search.engine import DaskEngine, InProcess, Pool
from marcha.optimize.chip_time import window_times_s
from marcha.search.evaluate import planned_walk
from marcha.search.space import SpaceError, decode, loads_space

ROOT = Path(__file__).resolve().parents[2]
TINY = """
[search]
seed = 5
generations = 2
popsize = 3
steps = 2
cases = ["nominal", "all combined"]
[fixed.gait]
samples_per_step = 20
[fixed.ga]
pop = 6
gens = 4
# the planned-acceleration GA (marcha.optimize.ga_setup.PLANNED): the played-consistent defaults' joint-rate
# clamp (max_step 2) cannot follow a 20-sample step, and this space is about the machinery
fitness = 0
correct = 0
warm_start = 1
max_step = 1.0
[space.gait]
Lp = { min = 40.0, max = 100.0 }
T = { min = 0.6, max = 1.2 }
[targets]
played_zmp_mean_mm = 200.0
"""


def test_the_found_gait_is_a_valid_firmware_parameter_file():
    """host/examples/search_best.toml (marcha search run on the example space): the loader and the
    firmware's limits take it, and it is a 20-step walk."""
    from marcha.gait.paramfile import load_param_file
    pf = load_param_file(ROOT / "host/examples/search_best.toml").check_firmware()
    assert pf.params.gait.k == 20 and pf.params.gait.samples_per_step <= 80
    assert "walks every case of the robustness set" in (ROOT / "host/examples/search_best.toml").read_text()


def test_the_fast_walk_meets_the_played_targets_and_the_window_proxy():
    """host/examples/fast_walk.toml (marcha search run host/examples/search_fast.toml): a 20-step
    firmware parameter file at >= 100 mm/s planned, its [app] group as the search walked it, its
    played trajectory within issue 14's targets (mean <= 8 mm, max <= 25 mm, 100 % inside by >= 10 mm),
    and its planner window (proxy) within 0.5 T."""
    from marcha.gait.paramfile import load_param_file
    from marcha.optimize.played import played_figures
    from marcha.optimize.chip_time import correction_poses
    from marcha.search.space import load_space
    path = ROOT / "host/examples/fast_walk.toml"
    pf = load_param_file(path).check_firmware()
    g = pf.params.gait
    assert g.k == 20 and g.Lp / 2 / g.T >= 100.0 and pf.params.ga.correct >= 1
    assert pf.app["sag_ff"] > 0 and "no fall in any case" in path.read_text()
    sp = load_space(ROOT / "host/examples/search_fast.toml")
    assert sp.targets["played_zmp_mean_mm"] == 8.0 and sp.targets["played_inside_pct"] == 100.0
    ref, q, hip, evals = planned_walk(pf.params, "optimized")
    f = played_figures(ref, q, hip).summary()
    assert f["zmp_mean_mm"] <= 8.0 and f["zmp_max_mm"] <= 25.0 and f["inside_pct"] == 100.0 and f["margin_min_mm"] >= 10.0
    win = window_times_s(evals, g.samples_per_step, pf.params.ga.harmonics, correction_poses(ref, pf.params.ga.correct))
    assert win.max() <= 0.5 * g.T


def test_the_example_space_file_loads():
    from marcha.search.space import load_space
    sp = load_space(ROOT / "host/examples/search_space.toml")
    assert [d.key for d in sp.dims][:3] == ["gait.Lp", "gait.T", "gait.Tsd"]
    assert sp.settings["steps"] == 20 and len(sp.cases) == 9 and sp.cases[0].name == "all combined"
    ps, why, _ = decode(sp, sp.u0())
    assert why is None and ps.gait.k == 20 and ps.gait.Lp == 60.0


@pytest.mark.parametrize("text, where", [
    ("[space.gait]\nLp = { min = 40.0, max = 130.0 }\nT = { min = 0.5, max = 1.0 }", r"space\.gait\.Lp\.max: 130 mm is outside the allowed range 0\.\.120 mm"),
    ("[space.gait]\nsamples_per_step = { min = 20, max = 100 }\nT = { min = 0.5, max = 1.0 }", r"samples_per_step\.max: 100 samples is outside the allowed range 4\.\.80"),
    ("[space.gait]\nLp = { min = 80.0, max = 40.0 }\nT = { min = 0.5, max = 1.0 }", r"space\.gait\.Lp: min 80 must be below max 40"),
    ("[space.gait]\nLq = { min = 1.0, max = 2.0 }\nT = { min = 0.5, max = 1.0 }", r"space\.gait\.Lq: unknown field"),
    ("[space.gait]\nTss = { min = 0.3, max = 0.6 }\nT = { min = 0.5, max = 1.0 }", r"space\.gait\.Tss: not searched: it follows T - Tsd"),
    ("[space.gait]\nLp = { min = 40.0, max = 80.0, start = 90.0 }\nT = { min = 0.5, max = 1.0 }", r"Lp\.start: 90 mm is outside the allowed range 40\.\.80 mm"),
    ("[space.gait]\nLp = { min = 40.0, max = 80.0 }", r"\[space\]: 1 searched field\(s\); CMA-ES needs at least 2"),
    ("[search]\ncases = [\"nominal\", \"ice\"]\n[space.gait]\nLp = { min = 40.0, max = 80.0 }\nT = { min = 0.5, max = 1.0 }", r"search\.cases: 'ice' is not a robustness case"),
    ("[search]\npopsize = 1\n[space.gait]\nLp = { min = 40.0, max = 80.0 }\nT = { min = 0.5, max = 1.0 }", r"search\.popsize: 1 is outside the allowed range 2\.\.256"),
    ("[search]\nsteps = 2.5\n[space.gait]\nLp = { min = 40.0, max = 80.0 }\nT = { min = 0.5, max = 1.0 }", r"search\.steps: 2\.5 must be a whole number"),
    ("[targets]\nplayed_inside_pct = 120\n[space.gait]\nLp = { min = 40.0, max = 80.0 }\nT = { min = 0.5, max = 1.0 }", r"targets\.played_inside_pct: 120 is outside the allowed range 0\.\.100"),
    ("[fixed.gait]\nHc = 150.0\n[space.gait]\nLp = { min = 40.0, max = 80.0 }\nT = { min = 0.5, max = 1.0 }", r"start point is not a valid parameter set: gait\.Hc = 150 mm"),
    ("[serach]\n", r"\[serach\]: unknown table"),
    ("[search\n", r"file: not valid TOML"),
])
def test_a_bad_space_file_names_the_field_and_the_range(text, where):
    with pytest.raises(SpaceError, match=where):
        loads_space(text, "s.toml")


def test_decode_rounds_onto_the_firmware_grid_and_rejects_what_is_left():
    sp = loads_space(TINY.replace("Lp = { min = 40.0, max = 100.0 }", "Tsd = { min = 0.05, max = 0.4 }"), "s.toml")
    ps, why, notes = decode(sp, [0.37, 0.5])
    # T 0.9 s on 20 samples: 45,000 us each; Tsd 0.1795 s -> 4 samples (0.18 s), Tss the rest
    assert why is None and ps.gait.T == 0.9 and ps.gait.Tsd == 0.18 and ps.gait.Tss == pytest.approx(0.72)
    sp2 = loads_space(TINY.replace("Lp = { min = 40.0, max = 100.0 }", "Hc = { min = 150.0, max = 215.0 }"), "s.toml")
    ps, why, _ = decode(sp2, [0.0, 0.5])
    assert ps is None and why.startswith("gait.Hc = 150 mm is not allowed") and "cannot reach the floor" in why


def test_the_planner_proxy_matches_bench_m4_on_the_default_gait():
    """The proxy's worst window of the default gait against the flash-model figure bench-m4 measured
    (docs/performance.md's budget lines, kept current by make doc-figures): within 10 %."""
    from marcha.gait.params import default_params
    text = (ROOT / "docs/performance.md").read_text(encoding="utf-8")
    m = re.search(r"worst of (\d+) windows: [\d.]+ s at CPI 1\.25, ([\d.]+) s by the flash model", text)
    assert m, "docs/performance.md: the planner window's budget line"
    from marcha.optimize.chip_time import correction_poses
    ps = default_params()
    ref, _, _, evals = planned_walk(ps, "optimized")
    cp = correction_poses(ref, ps.ga.correct, ps.ga.fitness)   # the defaults' hip correction and CoM targets
    win = window_times_s(evals, ps.gait.samples_per_step, ps.ga.harmonics, cp, sag=True)   # the defaults' sag_ff 100
    assert len(win) == int(m.group(1))
    assert win.max() == pytest.approx(float(m.group(2)), rel=0.10)
    # fewer samples per step, fewer instants to plan per window
    assert window_times_s(evals, 40, ps.ga.harmonics).max() < 0.6 * window_times_s(evals, 80, ps.ga.harmonics).max()


def test_the_planner_proxy_counts_the_correction_poses():
    """[ga] correct: the windowed correction's IK poses per window (each iteration's range, a neighbour
    each side) at CORRECT_POSE_S each; the default gait's middle windows: 200 poses for one iteration
    (80 instants + 2 x 59 preview + 2), 518 for two; fewer samples a step, fewer poses."""
    from marcha.gait import reference as gait
    from marcha.gait.params import default_params, make
    from marcha.optimize.chip_time import CORRECT_POSE_S, correction_poses
    ps = default_params()
    ref = gait.reference(ps.gait)
    assert not correction_poses(ref, 0).any()
    p1, p2 = correction_poses(ref, 1), correction_poses(ref, 2)
    assert len(p1) == 7 and p1[3] == 200 and p2[3] == 518 and (p2 > p1).all()
    ev = np.ones(len(ref.t))
    base = window_times_s(ev, 80, ps.ga.harmonics)
    assert np.allclose(window_times_s(ev, 80, ps.ga.harmonics, p2) - base, p2 * CORRECT_POSE_S)
    g40 = make("gait", dict(ps.gait.as_dict(), samples_per_step=40))
    assert correction_poses(gait.reference(g40), 2).max() < 0.6 * p2.max()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The tiny search in this process, uninterrupted."""
    sp = loads_space(TINY, "tiny.toml")
    out = tmp_path_factory.mktemp("ref")
    st = R.run_search(sp, TINY, out, InProcess(), resume=False, progress=False)
    return sp, st, out


def test_the_tiny_search_finds_and_ranks(reference):
    sp, st, _ = reference
    res = st.results
    assert [r["index"] for r in res] == list(range(6)) and st.generation == 2
    assert all(r["generation"] == r["index"] // 3 for r in res)
    # 2-step walks: short, slow (the start and stop phases), but they walk: every candidate feasible
    feas = [r for r in res if r["feasible"]]
    assert feas, [r["fail"] for r in res]
    for r in feas:
        assert [c["case"] for c in r["cases"]] == ["all combined", "nominal"]
        assert r["speed_mm_s"] == pytest.approx(min(c["speed_mm_s"] for c in r["cases"]))
        assert 0.0 < r["speed_mm_s"] < r["values"]["gait"]["Lp"] / 2 / r["values"]["gait"]["T"] * 1.2
        assert r["f"] == -r["speed_mm_s"] and r["window_s"] <= r["window_budget_s"]
    b = R.best(res)
    assert b["speed_mm_s"] == max(r["speed_mm_s"] for r in feas)
    fr = R.front(res)
    assert b in fr
    for r in feas:   # nothing on the front is beaten on both figures
        assert not any(o["speed_mm_s"] > r["speed_mm_s"] and o["margin_mm"] > r["margin_mm"] for o in feas) or r not in fr


def test_dask_gives_the_same_results(reference, tmp_path):
    sp, st, _ = reference
    out = tmp_path
    eng = DaskEngine("local", 2)          # two worker processes: the tasks and results are pickled
    try:
        st2 = R.run_search(sp, TINY, out, eng, resume=False, progress=False)
    finally:
        eng.close()
    assert [R.comparable(r) for r in st2.results] == [R.comparable(r) for r in st.results]


def test_an_interrupted_search_resumes_to_the_same_results(reference, tmp_path):
    sp, st, _ = reference
    eng = Pool(2)
    try:
        with pytest.raises(R.Interrupted):      # inside generation 0 (CMA-ES not told yet)
            R.run_search(sp, TINY, tmp_path, eng, resume=False, progress=False, stop_after=1)
        mid = R.load_state(tmp_path, sp, TINY, resume=True)
        assert mid.generation == 0 and len(mid.pending["results"]) == 1
        with pytest.raises(R.Interrupted):      # resumed, then stopped inside generation 1
            R.run_search(sp, TINY, tmp_path, eng, resume=True, progress=False, stop_after=3)
    finally:
        eng.close()
    mid = R.load_state(tmp_path, sp, TINY, resume=True)
    assert mid.generation == 1 and len(mid.pending["results"]) == 1
    st2 = R.run_search(sp, TINY, tmp_path, InProcess(), resume=True, progress=False)
    assert [R.comparable(r) for r in st2.results] == [R.comparable(r) for r in st.results]
    # another space file does not resume this checkpoint
    with pytest.raises(R.SearchError, match="another space file"):
        R.load_state(tmp_path, sp, TINY + "\n# changed\n", resume=True)


def test_the_cli_writes_the_best_file_and_the_front(reference, tmp_path):
    sp, st, out = reference
    space = tmp_path / "tiny.toml"
    space.write_text(TINY)
    shutil.copy(out / R.CHECKPOINT, tmp_path / R.CHECKPOINT)   # complete: the command only writes
    r = CliRunner().invoke(main, ["search", "run", str(space), "--out", str(tmp_path), "--jobs", "1", "--no-progress"])
    assert r.exit_code == 0, r.output
    b = R.best(st.results)
    assert f"best: candidate {b['index']}: worst-case speed {b['speed_mm_s']:.1f} mm/s" in r.output
    from marcha.gait.paramfile import load_param_file
    pf = load_param_file(tmp_path / "best.toml").check_firmware()
    assert pf.params.gait.Lp == pytest.approx(b["values"]["gait"]["Lp"]) and pf.params.gait.k == 2
    assert (tmp_path / "front.png").stat().st_size > 1000
    rows = (tmp_path / "candidates.csv").read_text().splitlines()
    assert len(rows) == 7 and rows[0].startswith("index,generation,feasible")
    assert f"| {b['index']} | {b['generation']} | {b['speed_mm_s']:.1f} |" in (tmp_path / "front.md").read_text()


def test_the_cli_refuses_a_bad_space_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[space.gait]\nLp = { min = 40.0, max = 130.0 }\nT = { min = 0.5, max = 1.0 }\n")
    for cmd in ("check", "run"):
        r = CliRunner().invoke(main, ["search", cmd, str(p), "--out", str(tmp_path)] if cmd == "run" else
                               ["search", cmd, str(p)])
        assert r.exit_code == 1 and "space.gait.Lp.max: 130 mm is outside the allowed range 0..120 mm" in r.output


def test_search_bench_checks_the_firmware_limits_first(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text("[gait]\nsamples_per_step = 100\nT = 1.0\n")
    r = CliRunner().invoke(main, ["search", "bench", str(p), "--elf", str(tmp_path / "none.elf")])
    assert r.exit_code == 1 and "gait.samples_per_step = 100" in r.output and "firmware takes at most 80" in r.output
    p.write_text("[gait]\nLp = 80.0\n")
    r = CliRunner().invoke(main, ["search", "bench", str(p), "--elf", str(tmp_path / "none.elf")])
    assert r.exit_code == 1 and "within the firmware's limits" in r.output and "none.elf: no such file" in r.output


# ---------------------------------------------------------------- the plan, its goals, the [app] group
SAG = """
[search]
seed = 5
popsize = 2
steps = 2
cases = ["nominal"]
[fixed.gait]
samples_per_step = 40
Zy = 0.0               # the ZMP at the footprint's centre (the sag goals leave its polygon)
Zx = 0.0
[fixed.ga]
pop = 6
gens = 4
correct = 1
fitness = 1
warm_start = 0
max_step = 0.0
[fixed.app]
sag_ff = 100
servo_punch = 40
[space.gait]
Lp = { min = 40.0, max = 100.0, start = 60.0 }
[space.app]
servo_slope = { min = 16, max = 64, start = 32 }
"""


def test_the_app_group_is_fixed_or_searched_and_reaches_the_tasks():
    """[fixed.app] and [space.app]: the firmware application group (servo compliance, sag feed-forward)
    is part of every candidate; servo_slope is searched over its allowed values 16, 32, 64."""
    sp = loads_space(SAG, "sag.toml")
    assert [d.key for d in sp.dims] == ["gait.Lp", "app.servo_slope"]
    assert sp.dims[1].choices == (16, 32, 64) and sp.dims[1].unit_of(32) == 0.5
    t = R.task_of(sp, 0, [0.5, 0.0])
    assert t["rejected"] is None
    assert t["values"]["app"]["sag_ff"] == 100 and t["values"]["app"]["servo_punch"] == 40
    assert t["values"]["app"]["servo_slope"] == 16 and t["values"]["app"]["servo_margin"] == 1   # the default
    assert [R.task_of(sp, 0, [0.5, u])["values"]["app"]["servo_slope"] for u in (0.26, 0.74, 1.0)] == [32, 32, 64]
    assert t["values"]["ga"]["correct"] == 1 and t["values"]["gait"]["Lp"] == 70.0


@pytest.mark.parametrize("text, where", [
    ("[fixed.app]\nsag_ff = 300\n", r"fixed\.app\.sag_ff: 300 % is outside the allowed range 0\.\.200"),
    ("[fixed.app]\nservo_slope = 33\n", r"fixed\.app\.servo_slope: 33 is not allowed; allowed: one of 2, 4, 8"),
    ("[fixed.app]\nsag = 1\n", r"fixed\.app\.sag: unknown field of \[app\]"),
    ("[space.app]\nservo_slope = { min = 17, max = 31 }\n", r"space\.app\.servo_slope: 17\.\.31 holds fewer than two"),
    ("[space.app]\nsag_ff = { min = 0, max = 100, step = 5 }\n", r"space\.app\.sag_ff\.step: an \[app\] field is a whole number"),
    ("[space.app]\nsag_ff = { min = 0, max = 250 }\n", r"space\.app\.sag_ff\.max: 250 % is outside the allowed range 0\.\.200"),
])
def test_a_bad_app_entry_names_the_field_and_the_range(text, where):
    base = "[space.gait]\nLp = { min = 40.0, max = 80.0 }\nT = { min = 0.5, max = 1.0 }\n"
    with pytest.raises(SpaceError, match=where):
        loads_space(base + text, "s.toml")


def test_the_search_plans_with_the_correction_and_plays_the_sag_goals():
    """A candidate's walk is the plan of marcha.optimize.walks (the [ga] correct hip, the fitness 1
    targets); its played figures are of that plan, whatever sag_ff; the physics walk plays the sag
    feed-forward's goals on servos with the [app] compliance."""
    from marcha.optimize.played import played_figures
    from marcha.optimize.walks import walk_joints
    from marcha.search.evaluate import _params, evaluate, servo_goals
    sp = loads_space(SAG, "sag.toml")
    t = R.task_of(sp, 0, sp.u0())
    ps, app = _params(t["values"])
    ref, q, hip, _ = planned_walk(ps, "optimized")
    ref2, q2, hip2 = walk_joints(ps, "optimized")
    assert np.array_equal(q, q2) and np.array_equal(hip, hip2) and np.array_equal(ref.hip, ref2.hip)
    ps0, _ = _params({"gait": t["values"]["gait"], "ga": dict(t["values"]["ga"], correct=0)})
    assert np.abs(planned_walk(ps0, "optimized")[0].hip - ref.hip).max() > 1.0      # the correction moved it
    goals = servo_goals(ref, q, hip, app)
    assert np.abs(np.degrees(goals - q)).max() > 1.0                               # sag offsets of degrees
    plan_pf = played_figures(ref, q, hip).summary()
    goal_pf = played_figures(ref, goals, hip).summary()
    # on the goals the sag offsets would count as pose errors (a ZMP outside the polygon at the switches)
    assert plan_pf["inside_pct"] == 100.0 and plan_pf["margin_min_mm"] > 5.0
    assert goal_pf["zmp_max_mm"] > plan_pf["zmp_max_mm"] + 10.0 and goal_pf["margin_min_mm"] < 0.0
    r100 = evaluate(t)
    r0 = evaluate(dict(t, values=dict(t["values"], app=dict(t["values"]["app"], sag_ff=0))))
    assert r100["played"] == plan_pf and r0["played"] == plan_pf
    assert r100["cases"][0]["forward_mm"] != r0["cases"][0]["forward_mm"]          # physics walks the goals
    # another compliance, another walk
    rs = evaluate(R.task_of(sp, 0, [sp.u0()[0], 1.0]))
    assert rs["values"]["app"]["servo_slope"] == 64 and rs["cases"][0]["forward_mm"] != r100["cases"][0]["forward_mm"]


def test_the_best_file_keeps_the_app_group(tmp_path):
    from marcha.gait.paramfile import load_param_file
    sp = loads_space(SAG, "sag.toml")
    t = R.task_of(sp, 0, [0.5, 1.0])
    r = dict(t, feasible=False, fail="test", f=1.0)
    p = tmp_path / "best.toml"
    p.write_text(R.best_param_text(sp, r))
    pf = load_param_file(p)
    assert pf.app["sag_ff"] == 100 and pf.app["servo_slope"] == 64 and pf.app["servo_punch"] == 40
    assert pf.params.ga.correct == 1 and pf.params.gait.Lp == 70.0


def test_physics_play_reports_the_played_figures_of_the_plan(tmp_path):
    """marcha physics play / robustness: the played figures are of the plan, so sag_ff (which only
    offsets the goals) leaves them as they are."""
    import json
    out = {}
    for ff in (0, 100):
        p = tmp_path / f"p{ff}.toml"
        p.write_text(f"[gait]\nk = 2\nsamples_per_step = 20\n[ga]\npop = 6\ngens = 4\ncorrect = 1\nfitness = 1\n"
                     f"warm_start = 0\n[app]\nsag_ff = {ff}\n")
        r = CliRunner().invoke(main, ["physics", "play", str(p), "--source", "ik", "--out", str(tmp_path / f"o{ff}"),
                                      "--no-gif", "--no-plots"])
        assert r.exit_code == 0, r.output
        out[ff] = json.loads((tmp_path / f"o{ff}" / "metrics.json").read_text())
    assert out[100]["played"] == out[0]["played"] and out[0]["played"]["inside_pct"] > 90.0
    assert out[100]["forward_mm"] != out[0]["forward_mm"]
