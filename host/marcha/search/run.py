"""The gait search loop: CMA-ES (pycma) over the space's unit cube, its checkpoint and resume, the
front of speed against worst-case margin, and the output files.

CMA-ES, because the objective is a black box that is discontinuous (a fall), noisy in the
parameters (the per-instant GA's choices move with every field) and costs a dozen physics walks:
CMA-ES needs no gradient or model of it, works from a small population, handles box bounds, and is
already the project's anchor optimizer (``marcha sweep``, PyPI ``cma``). A Bayesian optimizer
would model a smooth response surface the falls do not have and add a dependency; the front is
taken from every evaluated candidate, so no multi-objective method is needed to draw it.

Determinism: the global NumPy generator pycma samples from is seeded from the search seed before
every generation's ``ask`` (so a resumed search asks what an uninterrupted one would), the asked
points are stored in the checkpoint before they are evaluated, candidate ``g * popsize + j`` is
point j of generation g, and ``tell`` takes the objectives in that order, whatever the engine.

Checkpoint (``checkpoint.pkl`` in the output folder, rewritten atomically after every evaluation):
the space file's text, the generation being evaluated with its points and the results already in,
and every earlier result (its point and objective). The CMA-ES object itself is not stored: a
pickled and restored pycma object samples differently from the live one (its mirrored sampling
keeps state the pickle drops), so a resume rebuilds it by replaying the search's own calls (seed,
``ask``, ``tell`` with the stored objectives) and checks that every replayed point equals the
stored one.
"""
from __future__ import annotations

import hashlib
import math
import os
import pickle
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from marcha.optimize.prng import instant_seed
from marcha.search.space import Space, decode

CHECKPOINT = "checkpoint.pkl"


class SearchError(RuntimeError):
    pass


class Interrupted(Exception):
    """Raised by stop_after (tests: an interruption after n evaluations)."""


@dataclass
class State:
    space_text: str
    es: object = None                       # rebuilt by replay (not pickled)
    generation: int = 0                     # generations told
    pending: dict | None = None             # {"gen", "X", "results": {index: result}}
    results: list = field(default_factory=list)
    wall_s: float = 0.0                     # evaluation wall time over all sessions

    def __getstate__(self):
        d = dict(self.__dict__)
        d["es"] = None
        return d

    def all_results(self) -> list[dict]:
        out = list(self.results)
        if self.pending:
            out += [self.pending["results"][k] for k in sorted(self.pending["results"])]
        return out


def _save(state: State, path: Path) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_bytes(pickle.dumps(state))
    os.replace(tmp, path)


def new_es(space: Space):
    import cma
    s = space.settings
    return cma.CMAEvolutionStrategy(space.u0(), s["sigma"], {"bounds": [0.0, 1.0], "seed": s["seed"] or 1,
                                                             "popsize": s["popsize"], "verbose": -9,
                                                             "tolfun": 0, "tolx": 0, "tolflatfitness": 10 ** 9})


def ask(space: Space, es, generation: int) -> list[np.ndarray]:
    """Generation g's points: the NumPy generator pycma samples from seeded from the search seed."""
    np.random.seed(instant_seed(space.settings["seed"], generation + 1) or 1)
    return [np.asarray(x, dtype=float) for x in es.ask()]


def new_state(space: Space, text: str) -> State:
    return State(text, new_es(space))


def replay(space: Space, st: State, where: str = "checkpoint"):
    """The CMA-ES object of a stored state: every told generation asked and told again, then the
    pending generation asked; each replayed point must equal the stored one."""
    es = new_es(space)
    pop = space.settings["popsize"]
    for g in range(st.generation):
        rows = st.results[g * pop:(g + 1) * pop]
        X = ask(space, es, g)
        if len(rows) != pop or any(not np.array_equal(x, np.asarray(r["u"])) for x, r in zip(X, rows)):
            raise SearchError(f"{where}: generation {g} does not replay (another pycma version?); use --fresh")
        es.tell(X, [r["f"] for r in rows])
    if st.pending is not None:
        X = ask(space, es, st.pending["gen"])
        if any(not np.array_equal(x, np.asarray(y)) for x, y in zip(X, st.pending["X"])):
            raise SearchError(f"{where}: generation {st.pending['gen']} does not replay (another pycma version?); "
                              "use --fresh")
    return es


def load_state(out_dir: Path, space: Space, text: str, resume: bool) -> State:
    p = out_dir / CHECKPOINT
    if resume and p.is_file():
        try:
            st = pickle.loads(p.read_bytes())
        except Exception as e:   # a torn or foreign file: say so, never crash on it
            raise SearchError(f"{p}: not a search checkpoint ({e}); remove it or use --fresh") from None
        if not isinstance(st, State):
            raise SearchError(f"{p}: not a search checkpoint; remove it or use --fresh")
        if hashlib.sha256(st.space_text.encode()).digest() != hashlib.sha256(text.encode()).digest():
            raise SearchError(f"{p}: the checkpoint is of another space file; use --fresh to start over")
        st.es = replay(space, st, str(p))
        return st
    return new_state(space, text)


def task_of(space: Space, index: int, u) -> dict:
    ps, why, notes = decode(space, u)
    values = space.values(u)
    if ps is not None:
        values = {"gait": ps.gait.as_dict(), "ga": ps.ga.as_dict(), "app": values["app"]}
    return {"index": index, "u": [float(x) for x in u], "values": values, "rejected": why, "repairs": notes,
            "cases": space.cases, "source": space.settings["source"], "targets": space.targets}


def run_search(space: Space, text: str, out_dir: Path, engine, resume: bool = True, progress: bool = True,
               stop_after: int | None = None, generations: int | None = None) -> State:
    """Run (or resume) the search to its last generation; returns the state (also in the checkpoint)."""
    from tqdm import tqdm
    out_dir.mkdir(parents=True, exist_ok=True)
    ck = out_dir / CHECKPOINT
    st = load_state(out_dir, space, text, resume)
    gens = generations or space.settings["generations"]
    pop = space.settings["popsize"]
    done_n = len(st.all_results())
    n_new = 0
    bar = tqdm(total=gens * pop, initial=min(done_n, gens * pop), desc="search", unit="eval", disable=not progress,
               dynamic_ncols=True)
    _postfix(bar, st)
    try:
        while st.generation < gens:
            g = st.generation
            if st.pending is None or st.pending["gen"] != g:
                X = ask(space, st.es, g)
                st.pending = {"gen": g, "X": X, "results": {}}
                _save(st, ck)
            X = st.pending["X"]
            todo = [task_of(space, g * pop + j, X[j]) for j in range(pop) if g * pop + j not in st.pending["results"]]
            t0 = time.perf_counter()
            for r in engine.map(todo):
                r = dict(r, generation=g, u=[float(x) for x in X[r["index"] - g * pop]])
                st.pending["results"][r["index"]] = r
                st.wall_s += time.perf_counter() - t0
                t0 = time.perf_counter()
                _save(st, ck)
                bar.update(1)
                _postfix(bar, st)
                n_new += 1
                if stop_after is not None and n_new >= stop_after:
                    raise Interrupted(f"stopped after {n_new} evaluations")
            fs = [st.pending["results"][g * pop + j]["f"] for j in range(pop)]
            st.es.tell(X, fs)
            st.results += [st.pending["results"][g * pop + j] for j in range(pop)]
            st.pending = None
            st.generation += 1
            _save(st, ck)
    finally:
        bar.close()
    return st


def _postfix(bar, st: State) -> None:
    b = best(st.all_results())
    if b is not None and b["feasible"]:
        bar.set_postfix_str(f"best {b['speed_mm_s']:.1f} mm/s (#{b['index']})")
    elif b is not None:
        bar.set_postfix_str("no feasible candidate yet")


def best(results: list[dict]) -> dict | None:
    """The fastest feasible candidate (lowest index on a tie), else the one that got furthest."""
    if not results:
        return None
    return min(results, key=lambda r: (r["f"], r["index"]))


def front(results: list[dict]) -> list[dict]:
    """The feasible candidates no other one beats on both worst-case speed and worst-case margin,
    fastest first."""
    feas = [r for r in results if r["feasible"] and not math.isnan(r["margin_mm"])]
    out = []
    for r in feas:
        if not any((o["speed_mm_s"] >= r["speed_mm_s"] and o["margin_mm"] >= r["margin_mm"]) and
                   (o["speed_mm_s"] > r["speed_mm_s"] or o["margin_mm"] > r["margin_mm"]) for o in feas):
            out.append(r)
    return sorted(out, key=lambda r: (-r["speed_mm_s"], r["index"]))


def comparable(r: dict) -> dict:
    """A result without its timing (what the engines must agree on)."""
    return {k: v for k, v in r.items() if k not in ("cpu_s",)}


# ---------------------------------------------------------------- output files
def _key_values(space: Space, r: dict) -> str:
    return ", ".join(f"{d.name} {r['values'][d.group][d.name]:g}" for d in space.dims)


def front_table(space: Space, fr: list[dict]) -> str:
    head = ["#", "gen", "worst speed mm/s", "worst margin mm", "nominal speed mm/s", "window s / budget s",
            "played ZMP mean mm", "parameters"]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    for r in fr:
        nom = next((c["speed_mm_s"] for c in r["cases"] if c["case"] == "nominal"), float("nan"))
        lines.append(f"| {r['index']} | {r['generation']} | {r['speed_mm_s']:.1f} | {r['margin_mm']:.1f} | {nom:.1f} | "
                     f"{r['window_s']:.3f} / {r['window_budget_s']:.3f} | {r['played']['zmp_mean_mm']:.1f} | "
                     f"{_key_values(space, r)} |")
    return "\n".join(lines) + "\n"


def results_csv(space: Space, results: list[dict]) -> str:
    import csv
    import io
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["index", "generation", "feasible", "f", "worst_speed_mm_s", "worst_margin_mm", "window_s",
                "played_zmp_mean_mm", "cases_walked", "fail"] + [d.key for d in space.dims])
    for r in results:
        w.writerow([r["index"], r["generation"], int(r["feasible"]), f"{r['f']:.3f}",
                    "" if r["speed_mm_s"] is None else f"{r['speed_mm_s']:.2f}",
                    "" if r["margin_mm"] is None else f"{r['margin_mm']:.2f}",
                    f"{r['window_s']:.4f}" if "window_s" in r else "",
                    f"{r['played']['zmp_mean_mm']:.2f}" if "played" in r else "",
                    sum(1 for c in r["cases"] if not c["fell"]), r["fail"] or ""]
                   + [r["values"][d.group][d.name] for d in space.dims])
    return buf.getvalue()


def front_plot(results: list[dict], fr: list[dict], path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    feas = [r for r in results if r["feasible"]]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    if feas:
        ax.scatter([r["speed_mm_s"] for r in feas], [r["margin_mm"] for r in feas], s=14, c="tab:gray",
                   label=f"feasible ({len(feas)} of {len(results)})")
    if fr:
        ax.plot([r["speed_mm_s"] for r in fr], [r["margin_mm"] for r in fr], "o-", color="tab:red", label="front")
    ax.axvline(100.0, color="k", ls=":", lw=1, label="target 100 mm/s")
    ax.set_xlabel("worst-case forward speed over the robustness set (mm/s)")
    ax.set_ylabel("worst-case CoP margin in the support polygon (mm, 5th percentile)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"gait search: {len(results)} candidates")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def best_param_text(space: Space, r: dict) -> str:
    from marcha.gait import params as P
    from marcha.gait.paramfile import ParamFile, to_toml
    from marcha.gait.paramfile import check_app_table
    ps = P.ParamSet(gait=P.make("gait", r["values"]["gait"]), ga=P.make("ga", r["values"]["ga"]))
    app = check_app_table(r["values"].get("app", {}))
    if r["feasible"]:
        status = (f"walks every case of the robustness set ({', '.join(v.name for v in space.cases)}) for "
                  f"{ps.gait.k} steps: worst-case speed {r['speed_mm_s']:.1f} mm/s, worst-case CoP margin "
                  f"{r['margin_mm']:.1f} mm; on-chip planner window (proxy) {r['window_s']:.3f} s of "
                  f"{r['window_budget_s']:.3f} s")
    else:
        status = f"NO candidate met every constraint; this one got furthest: {r['fail']}"
    header = (f"marcha search: candidate {r['index']} of {space.source} (seed {space.settings['seed']})\n{status}")
    # the [app] group as walked (servo compliance, sag feed-forward): the physics commands read it too
    return to_toml(ParamFile("search", ps, app), header)


def write_outputs(space: Space, st: State, out_dir: Path) -> dict:
    import json
    results = st.all_results()
    fr = front(results)
    b = best(results)
    files = {}
    (out_dir / "front.md").write_text(front_table(space, fr), encoding="utf-8")
    files["front"] = out_dir / "front.md"
    (out_dir / "candidates.csv").write_text(results_csv(space, results), encoding="utf-8")
    files["candidates"] = out_dir / "candidates.csv"
    files["plot"] = front_plot(results, fr, out_dir / "front.png")
    if b is not None:
        (out_dir / "best.toml").write_text(best_param_text(space, b), encoding="utf-8")
        files["best"] = out_dir / "best.toml"
    n_feas = sum(1 for r in results if r["feasible"])
    summary = {"space": space.source, "seed": space.settings["seed"], "evaluations": len(results),
               "feasible": n_feas, "generations_told": st.generation,
               "evaluation_wall_s": st.wall_s, "cpu_s_per_eval": float(np.mean([r["cpu_s"] for r in results]))
               if results else None, "best": b and {k: b[k] for k in ("index", "feasible", "speed_mm_s", "margin_mm",
                                                                       "fail", "values")},
               "front": [{k: r[k] for k in ("index", "speed_mm_s", "margin_mm")} for r in fr]}
    (out_dir / "search.json").write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    files["summary"] = out_dir / "search.json"
    return files
