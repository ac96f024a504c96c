"""The largest disturbance a walk survives, by bisection with the firmware in the loop.

Cells: a push (marcha.physics.disturb.Push: 20 ms on the pelvis, dv of the whole robot) in each of
+x, -x, +y, -y at each of the four phases of the walk's middle step (k // 2); the floor slope uphill,
downhill, across with the left side up and across with the right side up; seeded bumps (two seeds).
Each cell's size runs on a grid (PUSH_GRID m/s, SLOPE_GRID deg, BUMP_GRID mm) up to a top; a trial
is one walk of `steps` steps (marcha.inloop.run.run_case, stopping at a fall) and survives when the
robot has not fallen by the end of the walk's standing second. ``bisect`` assumes survival is
monotone in the size: it tries the top, then halves the bracket between the largest size survived
(0: the undisturbed walk, which every table also runs) and the smallest that fell, to one grid step.

Every trial's outcome is cached (a JSON line per trial in ``cache.jsonl`` of the output folder, keyed
by the walk's whole parameter set, its steps, the world and a digest of the SITL binary and the
physics package: marcha.inloop.run.cache_salt), so an interrupted run resumes where it stopped and
a second table of the same walk costs nothing.
"""
from __future__ import annotations

import hashlib
import json
import math
import threading
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Callable

from marcha.physics.disturb import DIRECTION_TEXT, PHASE_TEXT, PHASES, Push
from marcha.physics.variant import Variant

PUSH_GRID, PUSH_TOP = 0.01, 1.00        # m/s
SLOPE_GRID, SLOPE_TOP = 0.5, 25.0       # deg
BUMP_GRID, BUMP_TOP = 0.5, 15.0         # mm
BUMP_SEEDS = (1, 2)
KINDS = ("push", "slope", "bumps")
DIRECTIONS = ("+x", "-x", "+y", "-y")
SLOPES = (("up", "slope up", 1.0, 0.0), ("down", "slope down", -1.0, 0.0),
          ("across-left", "slope across, left side up", 0.0, 1.0),
          ("across-right", "slope across, right side up", 0.0, -1.0))


@dataclass(frozen=True)
class Cell:
    kind: str           # push / slope / bumps
    row: str            # push: direction; slope: up/down/across-*; bumps: seed
    col: str            # push: phase; else ""
    grid: float
    top: float

    @property
    def n(self) -> int:
        return int(round(self.top / self.grid))

    @property
    def name(self) -> str:
        return f"{self.kind} {self.row}" + (f" {self.col}" if self.col else "")

    def variant(self, value: float, step: int | None = None) -> Variant:
        v = round(value, 6)
        if self.kind == "push":
            return Variant(f"push {self.row} {v:g} m/s {self.col}", push=Push(v, self.row, self.col, step))
        if self.kind == "slope":
            _, label, up, across = next(s for s in SLOPES if s[0] == self.row)
            return Variant(f"{label} {v:g} deg", slope_deg=up * v, cross_slope_deg=across * v)
        return Variant(f"bumps {v:g} mm seed {self.row}", bumps_mm=v, bumps_seed=int(self.row))


def cells(kinds=KINDS) -> list[Cell]:
    out = []
    if "push" in kinds:
        out += [Cell("push", d, p, PUSH_GRID, PUSH_TOP) for d in DIRECTIONS for p in PHASES]
    if "slope" in kinds:
        out += [Cell("slope", s[0], "", SLOPE_GRID, SLOPE_TOP) for s in SLOPES]
    if "bumps" in kinds:
        out += [Cell("bumps", str(s), "", BUMP_GRID, BUMP_TOP) for s in BUMP_SEEDS]
    return out


def bisect(survives: Callable[[int], bool], n: int) -> tuple[int, bool, list[tuple[int, bool]]]:
    """The largest grid index 0..n that survives, assuming index 0 does and survival is monotone:
    (index, whether it is the top n (the top survived: the limit is at least there), the trials
    (index, survived) in order)."""
    if n < 1:
        raise ValueError(f"bisect: the grid has {n} steps; at least 1")
    trials = []

    def t(i: int) -> bool:
        ok = bool(survives(i))
        trials.append((i, ok))
        return ok

    if t(n):
        return n, True, trials
    lo, hi = 0, n
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if t(mid):
            lo = mid
        else:
            hi = mid
    return lo, False, trials


def trials_bound(n: int) -> int:
    """The most trials bisect makes on a grid of n steps."""
    return 1 + math.ceil(math.log2(max(n, 2)))


class Cache:
    """Trial outcomes by key, one JSON line each in a file (appended as they come; thread-safe)."""

    def __init__(self, path: Path | None):
        self.path = path
        self.data: dict[str, dict] = {}
        self._lock = threading.Lock()
        if path and path.exists():
            for line in path.read_text(encoding="utf-8").splitlines():
                try:
                    d = json.loads(line)
                    self.data[d["key"]] = d
                except (ValueError, KeyError, TypeError):
                    continue          # a line cut by an interrupted run
        self.hits = 0

    def get(self, key: str) -> dict | None:
        with self._lock:
            d = self.data.get(key)
            if d is not None:
                self.hits += 1
            return d

    def put(self, key: str, value: dict) -> None:
        with self._lock:
            d = dict(value, key=key)
            self.data[key] = d
            if self.path:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                with self.path.open("a", encoding="utf-8") as f:
                    f.write(json.dumps(d) + "\n")


def trial_key(walk_toml: str, steps: int, variant: Variant, salt: str) -> str:
    v = asdict(replace(variant, name=""))
    text = json.dumps({"params": walk_toml, "steps": steps, "variant": v, "salt": salt}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


class _Stopped(Exception):
    """A trial not started because another failed."""


@dataclass
class Table:
    label: str
    steps: int
    push_step: int
    support: str
    nominal_fell: bool
    results: dict        # cell name -> {"value", "at_least", "trials": [[value, survived], ...]}

    def value(self, c: Cell) -> tuple[float, bool]:
        r = self.results[c.name]
        return r["value"], r["at_least"]


def measure(walks, kinds=KINDS, jobs: int = 2, cache: Cache | None = None, progress: bool = True,
            runner: Callable | None = None, salt: str | None = None, push_step: int | None = None) -> list[Table]:
    """The limits table of each walk (marcha.inloop.run.Walk); runner(walk, variant) -> fell (bool)
    (default: a firmware-in-the-loop walk stopping at a fall); cells of every walk run `jobs` at a time."""
    from tqdm import tqdm
    from marcha.inloop import run as irun
    cache = cache or Cache(None)
    if runner is None:
        def runner(w, v):
            return bool(irun.run_case(w, v, stop_on_fall=True).metrics["fell"])
        salt = salt or irun.cache_salt()
    salt = salt or "stand-in"
    cs = cells(kinds)
    total = sum(trials_bound(c.n) for c in cs) * len(walks) + len(walks)
    bar = tqdm(total=total, desc="limits (SITL)", unit="walk", disable=not progress)
    lock = threading.Lock()

    stop = threading.Event()         # set by the first failing trial: no new trial starts

    def trial(w, v: Variant) -> bool:
        if stop.is_set():
            raise _Stopped()
        key = trial_key(w.toml, w.steps, v, salt)
        hit = cache.get(key)
        if hit is None:
            try:
                fell = runner(w, v)
            except BaseException:
                stop.set()
                raise
            cache.put(key, {"case": v.name, "walk": w.label, "fell": bool(fell)})
        else:
            fell = hit["fell"]
        with lock:
            bar.update(1)
        return not fell

    def one(wc):
        w, c = wc
        idx, top, tr = bisect(lambda i: trial(w, c.variant(i * c.grid, push_step)), c.n)
        with lock:     # the trials bisect did not need
            bar.update(trials_bound(c.n) - len(tr))
        return {"value": round(idx * c.grid, 6), "at_least": top,
                "trials": [[round(i * c.grid, 6), ok] for i, ok in tr]}

    try:
        nominal = {id(w): trial(w, Variant("nominal")) for w in walks}
        work = [(w, c) for w in walks for c in cs]
        ex = ThreadPoolExecutor(max_workers=max(1, jobs))
        try:
            futs = [ex.submit(one, wc) for wc in work]
            wait(futs, return_when=FIRST_EXCEPTION)
            errors = [f.exception() for f in futs if f.done() and f.exception() is not None]
            first = next((e for e in errors if not isinstance(e, _Stopped)), None)
            if first is not None:
                raise first
            res = [f.result() for f in futs]
        except BaseException:        # a failed trial or Ctrl-C: no new trial starts (the cache keeps those done)
            stop.set()
            ex.shutdown(wait=True, cancel_futures=True)
            raise
        ex.shutdown()
    finally:
        bar.close()
    out = []
    for i, w in enumerate(walks):
        k = w.steps
        j = k // 2 if push_step is None else push_step
        r = {c.name: res[i * len(cs) + n] for n, c in enumerate(cs)}
        out.append(Table(w.label, k, j, "right" if j % 2 == 0 else "left", not nominal[id(w)], r))
    return out


def _cell_text(t: Table, c: Cell, fmt: str) -> str:
    if c.name not in t.results:
        return "-"
    v, top = t.value(c)
    return (">= " if top else "") + fmt.format(v)


def format_tables(tables: list[Table], kinds=KINDS) -> list[str]:
    """The push table (direction x phase) and the floor table, every walk's figure in each cell
    ('A / B' for two walks), markdown."""
    names = " / ".join(t.label for t in tables)
    t0 = tables[0]
    out = [f"largest disturbance survived over {t0.steps} steps, firmware in the loop (SITL on the physics world) "
           f"[physics, firmware in the loop]: {names}"]
    for t in tables:
        if t.nominal_fell:
            out.append(f"warning: {t.label}: the undisturbed walk falls; every limit is 0")
    if "push" in kinds:
        out += ["", f"| push, m/s (20 ms on the pelvis; step {t0.push_step}, {t0.support} support) | "
                + " | ".join(PHASE_TEXT[p] for p in PHASES) + " |", "|---|" + "---|" * len(PHASES)]
        for d in DIRECTIONS:
            cl = [Cell("push", d, p, PUSH_GRID, PUSH_TOP) for p in PHASES]
            out.append(f"| {DIRECTION_TEXT[d]} | " + " | ".join(" / ".join(_cell_text(t, c, "{:.2f}") for t in tables)
                                                             for c in cl) + " |")
    floor = [c for c in cells(kinds) if c.kind != "push"]
    if floor:
        out += ["", "| floor | " + " | ".join(t.label for t in tables) + " |", "|---|" + "---|" * len(tables)]
        for c in floor:
            if c.kind == "slope":
                label = next(s[1] for s in SLOPES if s[0] == c.row) + ", deg"
                fmt = "{:.1f}"
            else:
                label, fmt = f"bumps, seed {c.row}, mm", "{:.1f}"
            out.append(f"| {label} | " + " | ".join(_cell_text(t, c, fmt) for t in tables) + " |")
    return out


def to_json(tables: list[Table]) -> dict:
    return {"kind": "physics, firmware in the loop", "grids": {"push_m_s": PUSH_GRID, "slope_deg": SLOPE_GRID,
                                                               "bumps_mm": BUMP_GRID},
            "walks": [asdict(t) for t in tables]}
