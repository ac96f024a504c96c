"""Walks with the firmware in the loop (marcha.inloop): one short SITL walk on the physics world with
a push, the bisection and its cache on a cheap stand-in, and the commands' errors. The long runs
(the robustness set, the limits tables) are `make physics-figures`'s, not the tests'."""
import json

import numpy as np
import pytest
from click.testing import CliRunner

from marcha.cli import main
from marcha.inloop import limits, run as irun
from marcha.physics.disturb import Push, push_time_s
from marcha.physics.variant import Variant


@pytest.fixture(scope="module")
def two_steps():
    return irun.load_walk(None, steps=2)


def test_a_short_sitl_walk_in_physics_is_measured_and_pushed_at_its_phase(two_steps, binary):
    """The defaults' 2-step walk, firmware in the loop: undisturbed it walks its plan (no fall, forward
    travel within 10 % of the plan's, heading within 1 deg), the walk starts 1 ms after the script's
    START; a 0.15 m/s push to the right at the end of step 1's single support (left support) starts at
    that phase's walk time and moves the centre of mass to the right."""
    a = irun.run_case(two_steps, Variant("nominal"), binary=binary)
    m = a.metrics
    assert m["engine"] == "sitl" and not m["fell"]
    assert m["walk_start_s"] == pytest.approx(irun.START_US / 1e6 + 0.001)
    assert m["forward_mm"] == pytest.approx(m["planned_forward_mm"], rel=0.10)
    assert abs(m["heading_change_deg"]) < 1.0
    assert "WALK_DONE" in a.events
    p = Push(0.15, "-y", "end-single", 1)
    b = irun.run_case(two_steps, Variant("push", push=p), binary=binary)
    t_push = push_time_s(p, two_steps.effective.params.gait)
    assert t_push == pytest.approx(0.3 + 1.0 + 0.7 - 0.02)
    assert b.metrics["push_at_s"] == pytest.approx(t_push, abs=1e-6)
    assert b.metrics["push_impulse_ns"] == pytest.approx(1.5137 * 0.15, rel=1e-3)
    # the torso's lateral velocity right after the push (10 ms rows of the record) against the walk's
    z, z0 = b.record, a.record
    t, t0 = z["t"] - z["walk_start_s"], z0["t"] - z0["walk_start_s"]
    i = int(np.searchsorted(t, t_push + 0.03))
    vy = (z["com"][i, 1] - z["com"][i - 2, 1]) / 0.02 - (z0["com"][i, 1] - z0["com"][i - 2, 1]) / 0.02
    assert t[i] == pytest.approx(t0[i])
    assert -0.2 < vy / 1000.0 < -0.05                      # m/s: a good part of the -0.15 m/s, to the right
    # the model clock: the same walk bit for bit until the push, then the torso off to the right
    before, after = t < t_push, (t > t_push) & (t < t_push + 0.2)
    assert np.array_equal(z["hip"][before], z0["hip"][before])
    assert (z["hip"][after, 1] - z0["hip"][after, 1]).min() < -2.0


def test_bisect_finds_the_threshold_of_a_monotone_stand_in():
    for thr, n in ((37, 100), (0, 100), (99, 100), (5, 6)):
        idx, top, trials = limits.bisect(lambda i: i <= thr, n)
        assert idx == thr and not top
        assert len(trials) <= limits.trials_bound(n)
        assert trials[0] == (n, False)
    idx, top, trials = limits.bisect(lambda i: True, 30)
    assert (idx, top, trials) == (30, True, [(30, True)])
    with pytest.raises(ValueError, match="at least 1"):
        limits.bisect(lambda i: True, 0)


def test_measure_on_a_stand_in_makes_the_table_and_resumes_from_its_cache(tmp_path):
    """A stand-in runner falls above a size that depends on the cell: the table holds each threshold to
    a grid step; an interrupted run (the stand-in fails on its 20th trial) leaves the trials done in
    the cache, and the next run makes only the rest."""
    walk = irun.load_walk(None, steps=12)
    thresholds = {"+x": 0.36, "-x": 0.25, "+y": 0.48, "-y": 0.20}
    calls = []

    def runner(w, v, fail_at=None):
        calls.append(v.name)
        if fail_at is not None and len(calls) == fail_at:
            raise irun.InLoopError("stand-in interrupted")
        if v.push is not None:
            return v.push.dv_m_s > thresholds[v.push.direction] + (0.05 if v.push.phase == "mid-double" else 0.0)
        if v.slope_deg or v.cross_slope_deg:
            return abs(v.slope_deg) + abs(v.cross_slope_deg) > (10.5 if v.slope_deg > 0 else 8.0)
        return v.bumps_mm > 5.5 + v.bumps_seed
    cache = limits.Cache(tmp_path / "cache.jsonl")
    with pytest.raises(irun.InLoopError):
        limits.measure([walk], cache=cache, progress=False, runner=lambda w, v: runner(w, v, 20), salt="s", jobs=1)
    done = len((tmp_path / "cache.jsonl").read_text().splitlines())
    assert done == 19
    calls.clear()
    cache = limits.Cache(tmp_path / "cache.jsonl")
    tables = limits.measure([walk], cache=cache, progress=False, runner=runner, salt="s", jobs=2)
    assert cache.hits == 19
    t = tables[0]
    assert (t.steps, t.push_step, t.support, t.nominal_fell) == (12, 6, "right", False)
    for c in limits.cells():
        v, top = t.value(c)
        if c.kind == "push":
            want = thresholds[c.row] + (0.05 if c.col == "mid-double" else 0.0)
        elif c.kind == "slope":
            want = 10.5 if c.row == "up" else 8.0
        else:
            want = 5.5 + int(c.row)
        assert want - c.grid - 1e-9 <= v <= want + 1e-9 and not top, c.name
    # a second table of the same walk costs nothing
    calls.clear()
    again = limits.measure([walk], cache=limits.Cache(tmp_path / "cache.jsonl"), progress=False, runner=runner,
                           salt="s")
    assert calls == [] and again[0].results == t.results
    # another firmware or physics (the salt) is a new trial
    limits.measure([walk], kinds=("bumps",), cache=limits.Cache(tmp_path / "cache.jsonl"), progress=False,
                   runner=runner, salt="other")
    assert len(calls) > 1
    text = "\n".join(limits.format_tables(tables + tables))
    assert "| +x (forward) | 0.36 / 0.36 |" in text and "step 6, right support" in text
    assert "| slope up, deg | 10.5 | 10.5 |" in text
    assert json.loads(json.dumps(limits.to_json(tables)))["walks"][0]["push_step"] == 6


def test_overrides_are_validated_with_the_file(tmp_path):
    w = irun.load_walk(None, steps=4, overrides=("app.sag_fb=0", "gait.Ep=12.5"))
    assert w.pf.app["sag_fb"] == 0 and w.pf.params.gait.Ep == 12.5 and w.steps == 4
    assert "sag_fb = 0" in w.toml and w.label == "defaults app.sag_fb=0 gait.Ep=12.5"
    for bad, reason in (("app.sag_fb", "GROUP.FIELD=VALUE"), ("arm.x=1", "group 'arm': one of gait, ga, app"),
                        ("app.sag_fb=lots", "is not a number"), ("app.sag_fb=900", "sag_fb"),
                        ("app.no_such_gain=1", "no_such_gain")):
        with pytest.raises(ValueError, match=reason):
            irun.load_walk(None, overrides=(bad,))


@pytest.mark.parametrize("argv, reason", [
    (["limits", "nope.toml"], "nope.toml: no such file"),
    (["limits", "{f}", "--only", "push,wind"], "--only 'push,wind': a comma-separated list of push, slope, bumps"),
    (["limits", "{f}", "--push-step", "12"], "--push-step 12: the walk has 12 steps (0..11)"),
    (["limits", "{f}", "--set", "app.sag_fb=900"], "sag_fb"),
    (["limits", "{f}", "--versus", "{f}"], "the second walk's parameters are the first's"),
    (["limits", "{f}", "--versus-set", "arm.x=1"], "group 'arm'"),
    (["robustness", "{f}", "--source", "ik"], "--source ik: a source of the Python playback (add --playback)"),
    (["robustness", "{f}", "--versus", "ik"], "--versus ik: a source of the Python playback"),
    (["robustness", "nope.toml"], "nope.toml: no such file"),
])
def test_command_errors_are_one_line_and_name_the_problem(argv, reason, tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("[gait]\nk = 4\n")
    r = CliRunner().invoke(main, ["physics"] + [a.replace("{f}", str(f)) for a in argv])
    assert r.exit_code == 1, r.output
    assert reason in r.output
    assert r.output.strip().count("\n") == 0
