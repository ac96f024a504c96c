"""`marcha search`: the gait search (marcha.search): CMA-ES over a space file's parameter ranges for
the fastest gait that walks every robustness case in physics; its check and its scaling figures."""
from __future__ import annotations

import os
import time
from pathlib import Path

import click

from marcha.cli.common import EXIT_INTERRUPTED, CliError


def _space(path: str):
    from marcha.search.space import SpaceError, load_space
    try:
        return load_space(path), Path(path).read_text(encoding="utf-8")
    except SpaceError as e:
        raise CliError(str(e)) from None


def _engine(jobs: int, cluster: str | None):
    from marcha.search.engine import EngineError, make_engine
    try:
        return make_engine(jobs, cluster)
    except EngineError as e:
        raise CliError(str(e)) from None


def _describe(space) -> list[str]:
    s = space.settings
    lines = [f"{space.source}: {len(space.dims)} searched fields, {s['generations']} generations x {s['popsize']} "
             f"candidates (seed {s['seed']}, sigma {s['sigma']:g}), walks of {s['steps']} steps, source {s['source']}",
             "cases (in evaluation order; a candidate stops at its first fall): " +
             ", ".join(v.name for v in space.cases)]
    t = space.targets
    lines.append("constraints: no fall in any case; on-chip planner window (proxy) <= "
                 f"{t['window_share']:g} T; played ZMP error mean "
                 + (f"<= {t['played_zmp_mean_mm']:g} mm" if t["played_zmp_mean_mm"] is not None else "(off)")
                 + "; max " + (f"<= {t['played_zmp_max_mm']:g} mm" if t["played_zmp_max_mm"] is not None else "(off)")
                 + "; played ZMP inside the support polygon "
                 + (f">= {t['played_inside_pct']:g} %" if t["played_inside_pct"] is not None else "(off)")
                 + ", smallest margin "
                 + (f">= {t['played_margin_min_mm']:g} mm" if t["played_margin_min_mm"] is not None else "(off)"))
    for d in space.dims:
        unit = "" if d.unit == "1" else f" {d.unit}"
        lines.append(f"  {d.key:<22} {d.lo:g}..{d.hi:g}{unit}, start {d.start:g}" + (f", step {d.step:g}" if d.step else ""))
    return lines


@click.group("search")
def search() -> None:
    """Gait search: the fastest gait that walks the whole robustness set in physics (CMA-ES)."""


@search.command("check")
@click.argument("space_file", metavar="SPACE.toml", type=click.Path(dir_okay=False))
def check_cmd(space_file) -> None:
    """Validate a search space file and print what it searches."""
    space, _ = _space(space_file)
    for line in _describe(space):
        click.echo(line)
    from marcha.search.space import decode
    ps, _, notes = decode(space, space.u0())
    click.echo(f"start point: a valid parameter set (T {ps.gait.T:g} s, Lp {ps.gait.Lp:g} mm: planned "
               f"{ps.gait.Lp / 2 / ps.gait.T:.1f} mm/s)" + (f"; repaired: {'; '.join(notes)}" if notes else ""))


@search.command("run")
@click.argument("space_file", metavar="SPACE.toml", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", default="out/search", show_default=True, type=click.Path(file_okay=False),
              help="folder for the checkpoint, best.toml, front.md / front.png, candidates.csv, search.json")
@click.option("--jobs", default=2, show_default=True, type=click.IntRange(1, 64),
              help="local worker processes (1: in this process); with --cluster local, the LocalCluster's workers")
@click.option("--cluster", default=None, metavar="ADDRESS",
              help="run the evaluations on a Dask distributed cluster: a scheduler address (tcp://host:8786) "
                   "or 'local' (a LocalCluster of --jobs workers)")
@click.option("--fresh", is_flag=True, help="ignore a checkpoint in --out and start over")
@click.option("--generations", type=click.IntRange(1, 10000), default=None,
              help="run to this many generations (default: the space file's); a later run resumes further")
@click.option("--progress/--no-progress", default=True, show_default=True, help="the progress bar (tqdm)")
def run_cmd(space_file, out_dir, jobs, cluster, fresh, generations, progress) -> None:
    """Run the search, or resume it from the checkpoint in --out, and write its results."""
    from marcha.search import run as R
    space, text = _space(space_file)
    out = Path(out_dir)
    for line in _describe(space):
        click.echo(line)
    engine = _engine(jobs, cluster)
    click.echo(f"engine: {engine.name}, {engine.workers} worker(s)" + (f" at {cluster}" if cluster else ""))
    t0 = time.perf_counter()
    interrupted = False
    try:
        st = R.run_search(space, text, out, engine, resume=not fresh, progress=progress, generations=generations)
    except R.SearchError as e:
        raise CliError(str(e)) from None
    except KeyboardInterrupt:
        interrupted = True
        import pickle
        st = pickle.loads((out / R.CHECKPOINT).read_bytes()) if (out / R.CHECKPOINT).is_file() else None
    except OSError as e:
        raise CliError(f"--out {out_dir}: {e}") from None
    finally:
        engine.close()
    if st is None:
        raise CliError("interrupted before the first evaluation", EXIT_INTERRUPTED)
    files = R.write_outputs(space, st, out)
    results = st.all_results()
    wall = time.perf_counter() - t0
    n_feas = sum(1 for r in results if r["feasible"])
    click.echo(f"{len(results)} candidates evaluated ({st.generation} generations told), {n_feas} feasible; "
               f"this session {wall:.0f} s wall")
    b = R.best(results)
    if b is not None and b["feasible"]:
        click.echo(f"best: candidate {b['index']}: worst-case speed {b['speed_mm_s']:.1f} mm/s over "
                   f"{len(space.cases)} cases, worst-case CoP margin {b['margin_mm']:.1f} mm, planner window (proxy) "
                   f"{b['window_s']:.3f} s of {b['window_budget_s']:.3f} s; {R._key_values(space, b)}")
    elif b is not None:
        click.echo(f"no feasible candidate; the furthest: candidate {b['index']}: {b['fail']}")
    fr = R.front(results)
    if fr:
        click.echo("front (worst-case speed against worst-case margin):")
        click.echo(R.front_table(space, fr), nl=False)
    click.echo("wrote " + ", ".join(str(f) for f in files.values()))
    if interrupted:
        click.echo(f"interrupted: run the same command again to resume from {out / R.CHECKPOINT}")
        raise SystemExit(EXIT_INTERRUPTED)


@search.command("scaling")
@click.argument("space_file", metavar="SPACE.toml", type=click.Path(dir_okay=False))
@click.option("--evals", "n_evals", default=4, show_default=True, type=click.IntRange(2, 256),
              help="candidates (the first of generation 0) each configuration evaluates")
@click.option("--overhead-tasks", default=40, show_default=True, type=click.IntRange(2, 10000),
              help="tasks without compute (a rejected candidate) for the engines' overhead per evaluation")
@click.option("--dask/--no-dask", "with_dask", default=True, show_default=True, help="also measure Dask (LocalCluster)")
def scaling_cmd(space_file, n_evals, overhead_tasks, with_dask) -> None:
    """Evaluations per minute with 1 and 2 workers (process pool, Dask LocalCluster) and each
    engine's overhead per evaluation; prints the machine's load, which the figures depend on."""
    import numpy as np
    from marcha.optimize.prng import instant_seed
    from marcha.search import run as R
    from marcha.search.engine import DaskEngine, Pool
    space, text = _space(space_file)
    st = R.new_state(space, text)
    np.random.seed(instant_seed(space.settings["seed"], 1) or 1)
    X = st.es.ask(number=max(n_evals, space.settings["popsize"]))[:n_evals]
    tasks = [R.task_of(space, i, x) for i, x in enumerate(X)]
    noop = [dict(tasks[0], index=i, rejected="scaling: no compute") for i in range(overhead_tasks)]
    click.echo(f"{len(tasks)} candidates of {space.source} (walks of {space.settings['steps']} steps, "
               f"{len(space.cases)} cases); {os.cpu_count()} CPUs, load average before: "
               + " ".join(f"{x:.2f}" for x in os.getloadavg()))
    configs = [("process pool, 1 worker", lambda: Pool(1)),
               ("process pool, 2 workers", lambda: Pool(2))]
    if with_dask:
        configs += [("Dask LocalCluster, 1 worker", lambda: DaskEngine("local", 1)),
                    ("Dask LocalCluster, 2 workers", lambda: DaskEngine("local", 2))]
    ref = None
    click.echo(f"{'engine':<30} {'start s':>8} {'evals/min':>10} {'CPU s/eval':>11} {'overhead ms/eval':>17}  same results")
    for name, make in configs:
        t0 = time.perf_counter()
        eng = make()
        t1 = time.perf_counter()
        list(eng.map(noop[:2]))                      # warm: imports in the workers
        t2 = time.perf_counter()
        list(eng.map(noop))
        over = (time.perf_counter() - t2) / len(noop)
        t3 = time.perf_counter()
        res = sorted(eng.map(tasks), key=lambda r: r["index"])
        wall = time.perf_counter() - t3
        eng.close()
        got = [R.comparable(r) for r in res]
        same = "reference" if ref is None else ("yes" if got == ref else "NO")
        ref = ref or got
        click.echo(f"{name:<30} {t1 - t0:>8.2f} {60.0 * len(tasks) / wall:>10.2f} "
                   f"{np.mean([r['cpu_s'] for r in res]):>11.2f} {1e3 * over:>17.2f}  {same}")
    click.echo("load average after: " + " ".join(f"{x:.2f}" for x in os.getloadavg()) +
               " (other jobs on the machine lower the 2-worker figures)")


@search.command("bench")
@click.argument("params_file", metavar="PARAMS.toml", type=click.Path(dir_okay=False))
@click.option("--elf", default="build/bench_m4/bench.elf", show_default=True, type=click.Path(dir_okay=False),
              help="the bench-m4 image (built by `make bench-m4`, or `make build/bench_m4/bench.elf`)")
def bench_cmd(params_file, elf) -> None:
    """The firmware's limits and the on-chip planner budget (bench-m4's emulated Cortex-M4, flash model)
    of a parameter file, e.g. a search's best.toml: every planner window within 50 % of the step T,
    every slice within 2 ms."""
    from marcha.gait.paramfile import load_param_file
    pf = load_param_file(params_file).check_firmware()
    click.echo(f"{params_file}: within the firmware's limits (data/params.toml firmware_max, the C validator's rules)")
    if not Path(elf).is_file():
        raise CliError(f"--elf {elf}: no such file; build it with `make build/bench_m4/bench.elf`")
    from marcha.bench.m4 import HarnessError
    from marcha.bench.plan_m4 import planner_figures
    try:
        w = planner_figures(Path(elf), pf)
    except HarnessError as e:
        raise CliError(f"bench: {e}") from None
    g = pf.params.gait
    click.echo(f"firmware planner on this gait (T {g.T:g} s, {g.samples_per_step} instants a window, GA pop "
               f"{pf.params.ga.pop} x {pf.params.ga.gens} generations), {w['n']} windows, Cortex-M4 at 72 MHz, flash model:")
    click.echo(f"  worst window ({w['worst']}): {w['instr']:,} instructions, {w['window_s']:.3f} s of "
               f"{w['budget_s']:.3f} s (50 % of the step)  {'PASS' if w['window_ok'] else 'FAIL'}")
    click.echo(f"  longest slice: {w['slice_instr']:,} instructions, {1e3 * w['slice_s']:.2f} ms of 2 ms "
               f"({w['slice_kind']})  {'PASS' if w['slice_ok'] else 'FAIL'}")
