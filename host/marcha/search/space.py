"""The search space file of `marcha search`: ranges of gait / GA parameters, the run's settings and
the constraints, validated like a parameter file (a bad entry raises ``SpaceError`` naming the file,
the table and field, the value and the allowed range).

    [search]                 # all optional
    seed = 17                # CMA-ES seed; the GA seed of every candidate derives from it
    generations = 8          # CMA-ES generations
    popsize = 6              # candidates per generation
    sigma = 0.25             # initial CMA-ES step, as a fraction of every range
    steps = 20               # gait.k of every walk (the walk each robustness case must finish)
    cases = "all"            # or a list of robustness case names (marcha.physics.robustness.CASES)
    source = "optimized"     # the walk played: "optimized" (what the firmware plays) or "smoothed"

    [base]
    params = "default.toml"  # the parameter file the candidates start from (relative to this file)

    [fixed.gait]             # values every candidate takes (on top of the base file)
    samples_per_step = 40

    [space.gait]             # the searched fields: min, max, optional start (default: the base value)
    Lp = { min = 40.0, max = 120.0 }       # and optional step (the value's grid from min; default the C unit)
    T = { min = 0.4, max = 1.2, start = 1.0 }
    [space.ga]
    pop = { min = 4, max = 16 }
    [fixed.app]              # the firmware application group (data/protocol.toml): servo compliance
    sag_ff = 100             # and the sag feed-forward, which the physics walks play (fixed or searched;
    [space.app]              # a field with a set of values, servo_slope, takes the one nearest u's
    servo_slope = { min = 16, max = 64 }   # place among them)

    [targets]                # constraints besides "every case walks every step without a fall"
    played_zmp_mean_mm = 40.0     # the played trajectory's mean ZMP error at most this (omit: off)
    played_zmp_max_mm = 25.0      # its largest ZMP error at most this (omit: off)
    played_inside_pct = 70.0      # its ZMP inside the support polygon at least this % of the ticks
    played_margin_min_mm = 10.0   # its smallest margin inside that polygon at least this (omit: off)
    window_share = 0.5            # the on-chip planner window (proxy) within this share of T

A candidate is a point u of the unit cube [0, 1]^d (one coordinate per searched field, in file
order); ``decode`` maps it to a parameter set: each field ``min + u (max - min)``, rounded for an
integer field or to its step, then the cross-field rules the firmware checks are met where that
is a rounding (T to a whole number of microseconds per sample, Tsd to the sample grid, Tss = T - Tsd,
Fp at least Lcp); what then still fails validation is a rejected candidate (its ParamError).
The [app] fields are whole numbers of their protocol.toml ranges; one with a set of values
(servo_slope) is searched over the index of that set.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from marcha.gait import params as P
from marcha.gait.params import ParamError, ParamSet

SEARCH_KEYS = {"seed": (0, 2 ** 32 - 1, int), "generations": (1, 10000, int), "popsize": (2, 256, int),
               "sigma": (1e-3, 1.0, float), "steps": None, "cases": None, "source": None}
SEARCH_DEFAULTS = {"seed": 17, "generations": 8, "popsize": 6, "sigma": 0.25, "steps": 20, "cases": "all",
                   "source": "optimized"}
TARGET_KEYS = {"played_zmp_mean_mm": (0.0, 1e6), "played_zmp_max_mm": (0.0, 1e6), "played_inside_pct": (0.0, 100.0),
               "played_margin_min_mm": (-1e6, 1e6), "window_share": (0.01, 1.0)}
TARGET_DEFAULTS = {"played_zmp_mean_mm": None, "played_zmp_max_mm": None, "played_inside_pct": None,
                   "played_margin_min_mm": None, "window_share": 0.5}
# fields a search does not move: Tss follows T - Tsd, k is [search] steps, seed derives from [search] seed
NOT_SEARCHED = {("gait", "Tss"): "it follows T - Tsd", ("gait", "k"): "set [search] steps",
                ("ga", "seed"): "the GA seed derives from [search] seed (or set it in [fixed.ga])"}
SEARCH_SOURCES = ("optimized", "smoothed")
SPACE_GROUPS = P.GROUPS + ("app",)      # [app]: the parameter file's firmware application group
TABLES = ("search", "base", "fixed", "space", "targets")


class SpaceError(ValueError):
    """A search space file refused: the message names the file, table.field, value and allowed range."""


@dataclass(frozen=True)
class Dim:
    group: str
    name: str
    lo: float
    hi: float
    start: float
    integer: bool
    step: float | None
    unit: str
    choices: tuple | None = None      # a field of a set of values: u picks the index among them

    @property
    def key(self) -> str:
        return f"{self.group}.{self.name}"

    def value(self, u: float) -> float:
        if self.choices:
            return self.choices[int(round(float(np.clip(u, 0.0, 1.0)) * (len(self.choices) - 1)))]
        v = self.lo + float(np.clip(u, 0.0, 1.0)) * (self.hi - self.lo)
        if self.integer:
            return int(min(self.hi, max(self.lo, round(v))))
        if self.step:
            v = self.lo + round((v - self.lo) / self.step) * self.step
            v = min(self.hi, max(self.lo, v))
        return float(round(v, 9))

    def unit_of(self, v: float) -> float:
        if self.choices:
            i = min(range(len(self.choices)), key=lambda j: abs(self.choices[j] - v))
            return i / (len(self.choices) - 1)
        return float(np.clip((v - self.lo) / (self.hi - self.lo), 0.0, 1.0))


@dataclass
class Space:
    source: str
    dims: list[Dim]
    base: dict[str, dict[str, Any]]        # gait, ga, app -> field -> value: base file + [fixed], the search's steps
    settings: dict[str, Any]
    targets: dict[str, float | None]
    cases: tuple = field(default_factory=tuple)   # marcha.physics.variant.Variant, in evaluation order

    @property
    def ga_seed(self) -> int:
        from marcha.optimize.prng import instant_seed
        return int(self.base["ga"]["seed"]) if self.settings.get("fixed_ga_seed") else \
            int(instant_seed(self.settings["seed"], 0)) & 0xFFFFFFFF

    def u0(self) -> np.ndarray:
        return np.array([d.unit_of(d.start) for d in self.dims])

    def values(self, u) -> dict[str, dict[str, Any]]:
        """The raw values of a candidate (before the cross-field repairs): group -> field -> value."""
        out = {g: dict(v) for g, v in self.base.items()}
        for d, x in zip(self.dims, np.asarray(u, dtype=float)):
            out[d.group][d.name] = d.value(x)
        out["ga"]["seed"] = self.ga_seed
        return out


def _err(src: str, where: str, msg: str) -> SpaceError:
    return SpaceError(f"{src}: {where}: {msg}")


def _num(src, where, v, lo, hi, kind=float, unit=""):
    u = f" {unit}" if unit and unit != "1" else ""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or (isinstance(v, float) and not math.isfinite(v)):
        raise _err(src, where, f"{v!r} is not a number; allowed range {lo:g}..{hi:g}{u}")
    if kind is int and v != int(v):
        raise _err(src, where, f"{v!r} must be a whole number; allowed range {lo:g}..{hi:g}{u}")
    if not lo <= v <= hi:
        raise _err(src, where, f"{v:g}{u} is outside the allowed range {lo:g}..{hi:g}{u}")
    return kind(v)


def repair(values: dict[str, dict[str, Any]]) -> list[str]:
    """Meet the cross-field rules that are roundings (in place); returns what was changed."""
    g = values["gait"]
    notes = []
    n = int(g["samples_per_step"])
    t_us = int(round(g["T"] * 1e6 / n)) * n
    if t_us != round(g["T"] * 1e6):
        notes.append(f"T {g['T']:g} -> {t_us / 1e6:g} s (whole us per sample)")
    g["T"] = t_us / 1e6
    dt = t_us // n
    tsd_us = max(dt, int(round(g["Tsd"] * 1e6 / dt)) * dt)
    g["Tsd"] = tsd_us / 1e6
    g["Tss"] = (t_us - tsd_us) / 1e6
    if g["Fp"] < g["Lcp"]:
        notes.append(f"Fp {g['Fp']:g} -> {g['Lcp']:g} mm (at least Lcp)")
        g["Fp"] = g["Lcp"]
    return notes


def decode(space: Space, u) -> tuple[ParamSet | None, str | None, list[str]]:
    """(parameter set, None, repairs) of a candidate, or (None, why it is rejected, repairs): the
    definition's ranges and cross-field rules, then the firmware's limits."""
    from marcha.gait.paramfile import check_app_table
    values = space.values(u)
    notes = repair(values)
    try:
        ps = ParamSet(gait=P.make("gait", values["gait"]), ga=P.make("ga", values["ga"]))
        P.check_firmware_limits(ps)
        check_app_table(values["app"])
    except ParamError as e:
        return None, str(e), notes
    return ps, None, notes


def _table(src, d, name) -> dict:
    v = d.get(name, {})
    if not isinstance(v, dict):
        raise _err(src, f"[{name}]", f"must be a table, got {v!r}")
    return v


def loads_space(text: str, source: str = "<string>", base_dir: Path | None = None) -> Space:
    from marcha.physics.robustness import CASES
    src = source
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise _err(src, "file", f"not valid TOML: {e}") from None
    for k in d:
        if k not in TABLES:
            raise _err(src, f"[{k}]", f"unknown table; known: {', '.join(TABLES)}")
    # [search]
    s = _table(src, d, "search")
    settings = dict(SEARCH_DEFAULTS)
    for k, v in s.items():
        if k not in SEARCH_KEYS:
            raise _err(src, f"search.{k}", f"unknown field; known: {', '.join(SEARCH_KEYS)}")
        settings[k] = v
    for k, rule in SEARCH_KEYS.items():
        if rule is not None:
            lo, hi, kind = rule
            settings[k] = _num(src, f"search.{k}", settings[k], lo, hi, kind)
    ks = P.SPECS["gait"][[x.name for x in P.SPECS["gait"]].index("k")]
    settings["steps"] = _num(src, "search.steps", settings["steps"], ks.min, ks.max, int, "steps")
    if settings["source"] not in SEARCH_SOURCES:
        raise _err(src, "search.source", f"{settings['source']!r}: one of {', '.join(SEARCH_SOURCES)} (the "
                   "optimizer's walk: the on-chip planner check counts its GA evaluations)")
    names = [v.name for v in CASES]
    cases = settings["cases"]
    if cases == "all":
        chosen = list(CASES)
    elif isinstance(cases, list) and cases and all(isinstance(c, str) for c in cases):
        for c in cases:
            if c not in names:
                raise _err(src, "search.cases", f"{c!r} is not a robustness case; known: {', '.join(names)}")
        if len(set(cases)) != len(cases):
            raise _err(src, "search.cases", "a case is named twice")
        chosen = [v for v in CASES if v.name in cases]
    else:
        raise _err(src, "search.cases", f"{cases!r}: \"all\" or a non-empty list of case names ({', '.join(names)})")
    # the hardest case first: a candidate stops at its first fall, so a weak one costs one walk
    chosen.sort(key=lambda v: (v.name != "all combined", names.index(v.name)))
    # [base]
    b = _table(src, d, "base")
    for k in b:
        if k != "params":
            raise _err(src, f"base.{k}", "unknown field; known: params")
    from marcha.gait.paramfile import ParamFileRejected, app_param_specs, defaults_param_file, load_param_file
    if "params" in b:
        if not isinstance(b["params"], str):
            raise _err(src, "base.params", f"{b['params']!r} must be a file name")
        p = Path(b["params"])
        if not p.is_absolute() and base_dir is not None:
            p = base_dir / p
        try:
            pf = load_param_file(p)
        except ParamFileRejected as e:
            raise _err(src, "base.params", str(e)) from None
    else:
        pf = defaults_param_file()
    base = {"gait": pf.params.gait.as_dict(), "ga": pf.params.ga.as_dict(), "app": dict(pf.app)}
    app_specs = {a["name"]: a for a in app_param_specs()}
    # [fixed]
    fx = _table(src, d, "fixed")
    for g, vals in fx.items():
        if g not in SPACE_GROUPS or not isinstance(vals, dict):
            raise _err(src, f"fixed.{g}", "a table [fixed.gait], [fixed.ga] or [fixed.app] of fields")
        for k, v in vals.items():
            if k not in base[g]:
                raise _err(src, f"fixed.{g}.{k}", f"unknown field of [{g}]")
            if (g, k) == ("gait", "k"):
                raise _err(src, "fixed.gait.k", NOT_SEARCHED[("gait", "k")])
            if g == "app":
                v = _app_value(src, f"fixed.app.{k}", v, app_specs[k])
            base[g][k] = v
    settings["fixed_ga_seed"] = "seed" in fx.get("ga", {})
    base["gait"]["k"] = settings["steps"]
    # [space]
    sp = _table(src, d, "space")
    dims = []
    for g, fields in sp.items():
        if g not in SPACE_GROUPS or not isinstance(fields, dict):
            raise _err(src, f"space.{g}", "a table [space.gait], [space.ga] or [space.app] of fields")
        specs = app_specs if g == "app" else {x.name: x for x in P.SPECS[g]}
        for k, r in fields.items():
            where = f"space.{g}.{k}"
            if k not in specs:
                raise _err(src, where, f"unknown field of [{g}]; known: {', '.join(specs)}")
            if (g, k) in NOT_SEARCHED:
                raise _err(src, where, f"not searched: {NOT_SEARCHED[(g, k)]}")
            if k in fx.get(g, {}):
                raise _err(src, where, f"also in [fixed.{g}]; a field is searched or fixed")
            if not isinstance(r, dict):
                raise _err(src, where, f"{r!r}: a table {{ min = .., max = .. }}")
            for rk in r:
                if rk not in ("min", "max", "start", "step"):
                    raise _err(src, f"{where}.{rk}", "unknown key; known: min, max, start, step")
            if g == "app":
                dims.append(_app_dim(src, where, r, specs[k], base["app"][k]))
                continue
            spec = specs[k]
            hi_allowed = spec.firmware_max if spec.firmware_max is not None else spec.max
            kind = int if spec.integer else float
            if "min" not in r or "max" not in r:
                raise _err(src, where, f"needs min and max (allowed range {spec.min:g}..{hi_allowed:g} {spec.unit})")
            lo = _num(src, f"{where}.min", r["min"], spec.min, hi_allowed, kind, spec.unit)
            hi = _num(src, f"{where}.max", r["max"], spec.min, hi_allowed, kind, spec.unit)
            if spec.firmware_max is not None and r["max"] > spec.firmware_max:
                raise _err(src, f"{where}.max", f"the firmware takes at most {spec.firmware_max:g}")
            if not lo < hi:
                raise _err(src, where, f"min {lo:g} must be below max {hi:g}")
            start = r.get("start", min(hi, max(lo, base[g][k])))
            start = _num(src, f"{where}.start", start, lo, hi, float, spec.unit)
            step = r.get("step", None if spec.integer else 1.0 / spec.c_scale)   # default: the C unit (um, us)
            if "step" in r:
                step = _num(src, f"{where}.step", step, 1e-9, hi - lo, float, spec.unit)
            dims.append(Dim(g, k, float(lo), float(hi), float(start), spec.integer, step, spec.unit))
    if len(dims) < 2:
        raise _err(src, "[space]", f"{len(dims)} searched field(s); CMA-ES needs at least 2")
    # [targets]
    t = _table(src, d, "targets")
    targets = dict(TARGET_DEFAULTS)
    for k, v in t.items():
        if k not in TARGET_KEYS:
            raise _err(src, f"targets.{k}", f"unknown field; known: {', '.join(TARGET_KEYS)}")
        targets[k] = _num(src, f"targets.{k}", v, *TARGET_KEYS[k])
    space = Space(source, dims, base, settings, targets, tuple(chosen))
    # the base itself (with [fixed]) must be a valid parameter set at its start point
    ps, why, _ = decode(space, space.u0())
    if ps is None:
        raise _err(src, "[base]/[fixed]/start", f"the start point is not a valid parameter set: {why}")
    return space


def _app_value(src: str, where: str, v, a: dict) -> int:
    """An [app] value by the firmware's rule (marcha.gait.paramfile.app_param_ok)."""
    from marcha.gait.paramfile import app_param_ok, app_param_range
    v = _num(src, where, v, a["min"], a["max"] if "off" not in a else max(a["max"], a["off"]), int, a.get("unit", ""))
    if not app_param_ok(a, v):
        raise _err(src, where, f"{v} is not allowed; allowed: {app_param_range(a)}")
    return v


def _app_dim(src: str, where: str, r: dict, a: dict, base_value: int) -> Dim:
    """A searched [app] field: whole numbers of its range, or the index of its set of values."""
    unit = a.get("unit", "1") or "1"
    if "min" not in r or "max" not in r:
        raise _err(src, where, f"needs min and max (allowed: {a['min']}..{a['max']})")
    if "step" in r:
        raise _err(src, f"{where}.step", "an [app] field is a whole number: no step")
    lo = _num(src, f"{where}.min", r["min"], a["min"], a["max"], int, unit)
    hi = _num(src, f"{where}.max", r["max"], a["min"], a["max"], int, unit)
    if not lo < hi:
        raise _err(src, where, f"min {lo:g} must be below max {hi:g}")
    choices = None
    if "values" in a:
        choices = tuple(v for v in a["values"] if lo <= v <= hi)
        if len(choices) < 2:
            raise _err(src, where, f"{lo}..{hi} holds fewer than two of the allowed values "
                                   f"{', '.join(str(v) for v in a['values'])}")
    start = _num(src, f"{where}.start", r.get("start", min(hi, max(lo, base_value))), lo, hi, int, unit)
    return Dim("app", where.rsplit(".", 1)[1], float(lo), float(hi), float(start), True, None, unit, choices)


def load_space(path: str | Path) -> Space:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise SpaceError(f"{p}: cannot read: {e}") from None
    return loads_space(text, str(p), p.parent)
