"""`marcha physics`: walks in the physics world (marcha.physics): play a trajectory or a parameter
file, the robustness set, the playback benchmark."""
from __future__ import annotations

import json
import time
from pathlib import Path

import click

from marcha.cli.common import CliError
from marcha.optimize.walks import SOURCES, SOURCES_HELP


def _gait_params(params_file):
    from marcha.gait.paramfile import defaults_param_file, load_param_file
    return (load_param_file(params_file) if params_file else defaults_param_file()).params


def _trajectory(source_path: str, params_file: str | None, source: str):
    """(walk played, its plan) of a CSV (the gait reference from --params or the defaults; the plan
    is the CSV itself) or a parameter file (planned and optimized here; the walk played is the plan
    turned into the servo goals by the [app] sag feed-forward)."""
    from marcha.physics import walk
    p = Path(source_path)
    if not p.is_file():
        raise CliError(f"{source_path}: no such file")
    try:
        if p.suffix.lower() == ".csv":
            traj = walk.read_csv(p, _gait_params(params_file).gait)
            return traj, traj
        if params_file:
            raise CliError("--params is for a CSV; a parameter file already holds the parameters")
        from marcha.gait.paramfile import load_param_file
        pf = load_param_file(p)
        return _walks(pf.params, source, f"{p.name} ({source})", pf.app)
    except walk.WalkError as e:
        raise CliError(str(e)) from None


def _param_file(source_path: str, params_file: str | None):
    """The parameter file of a play: the PARAMS.toml itself, a CSV's --params, or the defaults."""
    from marcha.gait.paramfile import ParamFileRejected, defaults_param_file, load_param_file
    path = params_file if Path(source_path).suffix.lower() == ".csv" else source_path
    try:
        return load_param_file(path) if path else defaults_param_file()
    except ParamFileRejected as e:
        raise CliError(str(e)) from None


def compliance_of(pf) -> tuple[int, int, int]:
    """The servos' compliance registers (margin, slope, punch) the firmware writes at torque-on from a
    parameter file's [app] group (servo_margin, servo_slope, servo_punch)."""
    return pf.app["servo_margin"], pf.app["servo_slope"], pf.app["servo_punch"]


def _from_params(ps, source: str, label: str, app: dict | None = None):
    """The walk of a parameter set; app: its [app] table (the sag feed-forward sag_ff turns the joints
    into the goals the firmware sends)."""
    return _walks(ps, source, label, app)[0]


def _walks(ps, source: str, label: str, app: dict | None = None):
    """(goals, plan) of a parameter set: the plan is the joints the robot is meant to take (the played
    trajectory's figures are of it), the goals what the firmware sends the servos (the plan with the
    [app] sag feed-forward's offsets; sag_ff 0 or no app: the plan itself)."""
    from tqdm import tqdm
    from marcha.gait.reference import sample_times
    from marcha.optimize.walks import walk_joints
    from marcha.physics import walk
    if source in ("optimized", "smoothed"):
        with tqdm(total=len(sample_times(ps.gait)), desc="optimizing", unit="instant", leave=False) as bar:
            ref, q, hip = walk_joints(ps, source, bar.update)
    else:
        ref, q, hip = walk_joints(ps, source)
    plan = walk.trajectory(ref, q, hip, label)
    if not (app and app.get("sag_ff", 0)):
        return plan, plan
    # the goals the firmware sends: the sag feed-forward of the planned joints, and the inputs of the
    # present-position feedback that the playback applies tick by tick ([app] sag_fb)
    from marcha.optimize import sag
    label += f" sag_ff {app['sag_ff']} %" + (f" sag_fb {app['sag_fb']} %" if app.get("sag_fb", 0) else "")
    return walk.trajectory(ref, sag.compensate(ref, q, hip, app), hip, label, sag.feedback_inputs(ref, q, hip, app)), plan


def _case(name: str):
    from marcha.physics.robustness import ALL
    for v in ALL:
        if v.name == name:
            return v
    raise CliError(f"--case {name!r}: one of {', '.join(repr(v.name) for v in ALL)}")


SOURCE_HELP = "for a parameter file, the walk to play: " + SOURCES_HELP


@click.group("physics")
def physics() -> None:
    """Walks in the physics world: the Bioloid GP in MuJoCo with simulated AX-18A servos."""


@physics.command("play")
@click.argument("source_path", metavar="TRAJ.csv|PARAMS.toml")
@click.option("--params", "params_file", type=click.Path(dir_okay=False),
              help="for a CSV: the parameter file it was made from (its gait reference; default: the defaults)")
@click.option("--source", type=click.Choice(SOURCES), default="optimized",
              show_default=True, help=SOURCE_HELP)
@click.option("--case", "case_name", default="nominal", show_default=True,
              help="a robustness case of `marcha physics robustness` (e.g. 'slope x2')")
@click.option("--out", "out_dir", default="out/physics", show_default=True, type=click.Path(file_okay=False),
              help="folder for the metrics, plots and the GIF")
@click.option("--gif/--no-gif", default=True, show_default=True, help="render the walk as a GIF (MuJoCo offscreen renderer, headless EGL)")
@click.option("--fps", default=25, show_default=True, type=click.IntRange(1, 50), help="GIF frames per second")
@click.option("--plots/--no-plots", default=True, show_default=True, help="the PNG plots (CoP on the floor, torso angles, swing height)")
def play_cmd(source_path, params_file, source, case_name, out_dir, gif, fps, plots) -> None:
    """Play a trajectory CSV (`marcha plan` / `marcha optimize`) or a parameter file in physics and
    report the walking figures."""
    from marcha.physics import walk
    from marcha.physics import walk_figures
    from dataclasses import replace
    traj, plan = _trajectory(source_path, params_file, source)
    # the servos' compliance of the parameter file, as the firmware writes it at torque-on
    variant = replace(_case(case_name), compliance=compliance_of(_param_file(source_path, params_file)))
    pb = walk.play(traj, variant, frames_every_s=1.0 / fps if gif else None, stop_on_fall=False)
    m = walk_figures.metrics(pb)
    from marcha.optimize.played import format_played, played_figures
    pf = played_figures(plan.ref, plan.q, plan.hip).summary()   # of the plan, not the sag offsets
    m["played"] = pf
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        mg, sl, pu = variant.compliance
        m["servo_compliance"] = {"margin": mg, "slope": sl, "punch": pu}
        lines = walk_figures.format_metrics(m) + [f"servos: compliance margin {mg}, slope {sl}, punch {pu} (the parameter "
                                          "file's [app] servo_margin/slope/punch)", "played trajectory (the goals at the tick as lib/app plays them, multi-body "
                                          "ZMP of the link centres; no physics):", *format_played(pf).splitlines()]
        (out / "metrics.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")
        (out / "metrics.json").write_text(json.dumps(m, indent=1) + "\n", encoding="utf-8")
        files = [out / "metrics.txt", out / "metrics.json"]
        if plots:
            files += walk_figures.plots(pb, out)
        if gif and pb.frames:
            files.append(walk_figures.write_gif(pb.frames, out / "walk.gif", fps))
    except OSError as e:
        raise CliError(f"--out {out_dir}: cannot write: {e}") from None
    for line in lines:
        click.echo(line)
    click.echo("wrote " + ", ".join(str(f) for f in files))


def versus_lines(rows: list[dict], other: list[dict], name: str, other_name: str) -> list[str]:
    from marcha.optimize import targets as tg
    t = tg.load()
    a = tg.verdicts(t.physics, [(r["case"], r) for r in rows])
    b = tg.verdicts(t.physics, [(r["case"], r) for r in other])
    return tg.format_versus(a, b, name, other_name)


@physics.command("robustness")
@click.argument("params_file", metavar="PARAMS.toml", type=click.Path(dir_okay=False))
@click.option("--playback", is_flag=True,
              help="play marcha.optimize's plan in the Python playback (no firmware) instead of running the SITL "
                   "in lockstep on the physics world (the firmware in the loop, the default)")
@click.option("--source", type=click.Choice(SOURCES), default=None,
              help="with --playback: " + SOURCE_HELP + " (default optimized); the SITL plays the firmware's own plan")
@click.option("--versus", type=click.Choice(SOURCES), default=None,
              help="with --playback: also play this source of the same file (e.g. ik: plain leg IK of the same hip, "
                   "no GA) and compare the two on every target figure")
@click.option("--cases", "case_set", type=click.Choice(["all", "classic", "disturbances"]), default="all",
              show_default=True, help="the nine cases of the robustness set (classic), the disturbances (pushes, "
                                      "slopes, bumps, rotor inertia), or both")
@click.option("--out", "out_dir", default="out/physics", show_default=True, type=click.Path(file_okay=False),
              help="folder for robustness.csv, robustness.md and targets.json")
@click.option("--jobs", default=2, show_default=True, type=click.IntRange(1, 16),
              help="cases at a time (a SITL and its bridge, or a playback process, per case)")
def robustness_cmd(params_file, playback, source, versus, case_set, out_dir, jobs) -> None:
    """The robustness set on a parameter file, with the firmware in the loop (the SITL in lockstep on
    the physics world): nominal, slope x2, friction 0.5 / 1.0, links +-10 %, torso +10 %, 10 ms
    latency, all combined, then the disturbances (pushes, floor slopes, bumps, rotor inertia x0.5 / x2);
    one table, one row a case, then the targets (host/marcha/data/targets.toml) with the worst case,
    over the nine cases and over the disturbances."""
    from marcha.physics import robustness
    from marcha.physics import walk_figures
    from marcha.inloop import cases as icases
    from dataclasses import replace
    if not playback and (source not in (None, "optimized") or versus):
        opt = f"--source {source}" if source not in (None, "optimized") else f"--versus {versus}"
        raise CliError(f"{opt}: a source of the Python playback (add --playback); the SITL plays the firmware's own "
                       "plan of the file")
    source = source or "optimized"
    if versus == source:
        raise CliError(f"--versus {versus}: the same as --source; pick another source (e.g. ik)")
    if not Path(params_file).is_file():
        raise CliError(f"{params_file}: no such file")
    pf = _param_file(params_file, None)
    comp = compliance_of(pf)
    cases = [replace(v, compliance=comp) for v in robustness.SETS[case_set]]
    other = None
    if playback:
        kind = "physics, Python playback"
        traj, plan = _trajectory(params_file, None, source)
        rows = robustness.run_cases(traj, cases=cases, jobs=jobs)
        if versus:
            traj_b, plan_b = _trajectory(params_file, None, versus)
            other = robustness.run_cases(traj_b, cases=cases, jobs=jobs)
        label, duration = traj.label, traj.duration_s
    else:
        kind = "physics, firmware in the loop"
        from marcha.gait.paramfile import ParamFileRejected
        from marcha.inloop import run as irun
        try:
            w = irun.load_walk(params_file)
        except ParamFileRejected as e:
            raise CliError(str(e)) from None
        try:
            rows = icases.run_cases(w, cases, jobs=jobs)
        except irun.InLoopError as e:
            raise CliError(str(e)) from None
        plan = w.plan
        label, duration = f"{w.label} (the SITL's firmware)", plan.duration_s
    table = walk_figures.markdown_table(rows)
    k = pf.params.gait.k
    out = Path(out_dir)
    record = {"file": str(params_file), "k": k, "kind": kind, "source": source if playback else "sitl",
              "label": label, "rows": rows}
    if other is not None:
        record["versus"] = {"source": versus, "label": traj_b.label, "rows": other}
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "robustness.csv").write_text(walk_figures.csv_text(rows), encoding="utf-8")
        (out / "robustness.md").write_text(f"{label} [{kind}]\n\n{table}", encoding="utf-8")
        if other is not None:
            (out / f"robustness_{versus}.csv").write_text(walk_figures.csv_text(other), encoding="utf-8")
        (out / "targets.json").write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    except OSError as e:
        raise CliError(f"--out {out_dir}: cannot write: {e}") from None
    from marcha.optimize.played import format_played, played_figures
    click.echo(f"{label}: {duration:.2f} s walk, {len(rows)} cases [{kind}]")
    click.echo(table, nl=False)
    for line in icases.set_targets(rows, k):
        click.echo(line)
    if other is not None:
        click.echo(f"{traj_b.label}: the same {len(other)} cases")
        click.echo(walk_figures.markdown_table(other), nl=False)
        for line in icases.set_targets(other, k, warn=False):
            click.echo(line)
        for line in versus_lines(rows, other, source, versus):
            click.echo(line)
    click.echo("played trajectory (the plan the goals of every case are made from; multi-body ZMP of the link "
               "centres, no physics):")
    click.echo(format_played(played_figures(plan.ref, plan.q, plan.hip).summary()))
    files = [out / "robustness.csv", out / "robustness.md"] + \
        ([out / f"robustness_{versus}.csv"] if other is not None else []) + [out / "targets.json"]
    click.echo("wrote " + ", ".join(str(f) for f in files))


@physics.command("limits")
@click.argument("params_file", metavar="PARAMS.toml", type=click.Path(dir_okay=False))
@click.option("--set", "overrides", multiple=True, metavar="GROUP.FIELD=VALUE",
              help="override a field of PARAMS.toml (e.g. --set app.sag_fb=0); repeatable")
@click.option("--versus", "versus_file", type=click.Path(dir_okay=False), default=None,
              help="a second parameter file, measured the same way and printed beside the first")
@click.option("--versus-set", "versus_overrides", multiple=True, metavar="GROUP.FIELD=VALUE",
              help="overrides of the second walk (of --versus, or of PARAMS.toml without --versus); repeatable")
@click.option("--steps", default=12, show_default=True, type=click.IntRange(2, 200), help="[gait] k of every walk")
@click.option("--only", "only", default="push,slope,bumps", show_default=True,
              help="the tables to measure: push, slope, bumps (comma-separated)")
@click.option("--push-step", type=click.IntRange(0, 199), default=None,
              help="the step the pushes act in (default: the middle step, k // 2)")
@click.option("--out", "out_dir", default="out/limits", show_default=True, type=click.Path(file_okay=False),
              help="folder for limits.json, limits.md and the trials' cache (cache.jsonl)")
@click.option("--jobs", default=2, show_default=True, type=click.IntRange(1, 16),
              help="walks at a time (a SITL and its bridge each)")
@click.option("--fresh", is_flag=True, help="ignore the cache of earlier trials (it is rewritten)")
def limits_cmd(params_file, overrides, versus_file, versus_overrides, steps, only, push_step, out_dir, jobs,
               fresh) -> None:
    """The largest push (per direction and phase of the step), floor slope and bump height a walk
    survives over --steps steps, by bisection with the firmware in the loop (the SITL in lockstep on
    the physics world); with --versus / --versus-set a second walk beside it (open loop beside closed
    loop). An interrupted run resumes from the cache in --out."""
    from marcha.gait.paramfile import ParamFileRejected
    from marcha.inloop import limits, run as irun
    kinds = tuple(k.strip() for k in only.split(",") if k.strip())
    bad = [k for k in kinds if k not in limits.KINDS]
    if bad or not kinds:
        raise CliError(f"--only {only!r}: a comma-separated list of {', '.join(limits.KINDS)}")
    if push_step is not None and push_step >= steps:
        raise CliError(f"--push-step {push_step}: the walk has {steps} steps (0..{steps - 1})")
    for f in (params_file, versus_file):
        if f and not Path(f).is_file():
            raise CliError(f"{f}: no such file")
    try:
        walks = [irun.load_walk(params_file, steps, overrides)]
        if versus_file or versus_overrides:
            walks.append(irun.load_walk(versus_file or params_file, steps, versus_overrides))
    except ParamFileRejected as e:
        raise CliError(str(e)) from None
    if len(walks) == 2 and walks[0].toml == walks[1].toml:
        raise CliError("--versus: the second walk's parameters are the first's")
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        cache_path = out / "cache.jsonl"
        if fresh and cache_path.exists():
            cache_path.unlink()
    except OSError as e:
        raise CliError(f"--out {out_dir}: cannot write: {e}") from None
    cache = limits.Cache(cache_path)
    try:
        tables = limits.measure(walks, kinds, jobs=jobs, cache=cache, push_step=push_step)
    except irun.InLoopError as e:
        raise CliError(f"{e} (the trials so far are in {cache_path}: run again to resume)") from None
    lines = limits.format_tables(tables, kinds)
    try:
        (out / "limits.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
        (out / "limits.json").write_text(json.dumps(limits.to_json(tables), indent=1) + "\n", encoding="utf-8")
    except OSError as e:
        raise CliError(f"--out {out_dir}: cannot write: {e}") from None
    for line in lines:
        click.echo(line)
    click.echo(f"{cache.hits} trials from the cache; wrote {out / 'limits.md'}, {out / 'limits.json'}")


@physics.command("bench")
@click.option("--params", "params_file", type=click.Path(dir_okay=False), help="parameter file (default: the defaults)")
@click.option("--source", type=click.Choice(SOURCES), default="optimized",
              show_default=True, help=SOURCE_HELP)
@click.option("--repeat", default=3, show_default=True, type=click.IntRange(1, 20), help="playbacks (the best one counts)")
def bench_cmd(params_file, source, repeat) -> None:
    """Walk playback speed in physics as a ratio to real time (one core; target >= 20x)."""
    from marcha.physics import walk
    ps = _gait_params(params_file)
    traj = _from_params(ps, source, source)
    best_loop = best_cpu = best_all = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        pb = walk.play(traj, stop_on_fall=False)
        t1 = time.perf_counter()
        best_all = t1 - t0 if best_all is None else min(best_all, t1 - t0)
        best_loop = pb.loop_s if best_loop is None else min(best_loop, pb.loop_s)
        best_cpu = pb.loop_cpu_s if best_cpu is None else min(best_cpu, pb.loop_cpu_s)
    sim_s = pb.physics_steps * 0.001
    click.echo(f"walk: {traj.label}, {traj.duration_s:.2f} s + {walk.SETTLE_S:g} s settle + {walk.END_S:g} s stand = "
               f"{sim_s:.2f} s simulated, {pb.physics_steps} physics steps of 1 ms, 10 ms servo ticks; best of {repeat}")
    click.echo(f"playback loop (servos, physics, goals, per-tick record), CPU time of this process: {best_cpu:.3f} s = "
               f"{sim_s / best_cpu:.1f}x real time ({1e6 * best_cpu / pb.physics_steps:.1f} us per physics step)")
    click.echo(f"the same loop in wall time: {best_loop:.3f} s = {sim_s / best_loop:.1f}x real time "
               f"(lower when other jobs share the cores); with the model build and set-up: {best_all:.3f} s = "
               f"{sim_s / best_all:.1f}x")
    click.echo(f"target >= 20x real time on one core: {'PASS' if sim_s / best_cpu >= 20 else 'FAIL'} (loop, CPU time)")


def plan_tick_goals(pf, steps: int | None = None):
    """The servo goals (K, 10) units at the 10 ms ticks of marcha.optimize's plan of a parameter file
    (steps: its [gait] k instead), as lib/app plays them (the [app] sag feed-forward included), and
    the plan's trajectory."""
    from dataclasses import replace
    from marcha.physics import walk
    from marcha.physics.world import World
    ps = pf.params
    if steps is not None:
        ps = replace(ps, gait=replace(ps.gait, k=steps))
    traj, plan = _walks(ps, "optimized", "plan", pf.app)
    return walk.tick_goals(traj, World()), plan


@physics.command("compare")
@click.argument("goals_path", metavar="GOALS.csv")
@click.option("--params", "params_file", type=click.Path(dir_okay=False),
              help="the parameter file the firmware walked (default: the defaults)")
@click.option("--steps", type=click.IntRange(1, 200), default=None, help="the walk's steps ([gait] k of --params by default)")
@click.option("--replay/--no-replay", default=True, show_default=True,
              help="replay the trace in a fresh physics world and print the torso's pose at its end, beside "
                   "the same with the plan's goals in place of the firmware's")
def compare_cmd(goals_path, params_file, steps, replay) -> None:
    """Hold the goals a SITL sent (`python -m marcha.physics.bridge --goals GOALS.csv`, e.g.
    MARCHA_SITL_PHYSICS="python -m marcha.physics.bridge --goals g.csv" marcha demo) against
    marcha.optimize's plan at the same 10 ms ticks, and replay both in physics."""
    import numpy as np
    from marcha.gait.paramfile import ParamFileRejected, defaults_param_file, load_param_file
    from marcha.physics import compare
    try:
        pf = load_param_file(params_file) if params_file else defaults_param_file()
    except ParamFileRejected as e:
        raise CliError(str(e)) from None
    try:
        tr = compare.read_goals(goals_path)
        goals, _ = plan_tick_goals(pf, steps)
        c = compare.compare(tr, goals)
    except compare.GoalTraceError as e:
        raise CliError(str(e)) from None
    for line in compare.format_compare(c):
        click.echo(line)
    if not replay:
        return
    end = int(tr.t_us[-1]) + 1_000_000
    s = compare.stand_row(tr)
    t_plan = np.concatenate([tr.t_us[:s + 1], c["start_us"] + compare.TICK_US * np.arange(len(goals))])
    g_plan = np.concatenate([tr.goal[:s], goals[:1], goals])
    for name, t in (("the firmware's goals", tr), ("the plan's goals (stand at its first tick)", tr.with_goals(t_plan, g_plan))):
        a = compare.replay(t, end)
        click.echo(f"replayed in physics, {name}: at {a['time_s'][-1]:.2f} s torso x {a['torso_x_m'][-1] * 1000:.1f} mm, "
                   f"y {a['torso_y_m'][-1] * 1000:.1f} mm; yaw {a['yaw_deg'][-1]:.1f} deg (max |yaw| "
                   f"{np.abs(a['yaw_deg']).max():.1f})")
