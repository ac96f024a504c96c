"""Gait and optimizer parameters, read from the one definition ``data/params.toml``.

Every parameter (name, group, unit, range, default, description and its C representation) is
defined once in ``data/params.toml``. This module builds the Python parameter classes from it
(``GaitParams`` for the group ``gait``, ``GaParams`` for ``ga``), validates values (ranges and
the cross-field rules), reads a user's TOML file and generates the C header and descriptor table
of ``lib/gait_params`` (``gen_params_header``, ``gen_params_table``), whose validator applies the
same rules to the same integers.

The cross-field rules are evaluated here on the C integers (um, us), exactly as the C validator
does, so the two languages accept and reject the same parameter sets.

A user file uses the same field names in the user units::

    [gait]
    Lp = 50.0      # mm
    T = 1.2        # s
    [ga]
    pop = 16
"""
from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from . import model
from .robot import ROBOT, Robot

C_TYPES = {"int32": ("int32_t", -2 ** 31, 2 ** 31 - 1), "uint16": ("uint16_t", 0, 2 ** 16 - 1),
           "uint32": ("uint32_t", 0, 2 ** 32 - 1)}
C_TYPE_CODE = {"int32": "PARAM_I32", "uint16": "PARAM_U16", "uint32": "PARAM_U32"}
GROUPS = ("gait", "ga")

# Cross-field rules of the gait group, in evaluation order; the C enum gait_rule_t has the same
# numbering (generated). 0 = plain range check.
GAIT_RULES = (
    ("RANGE", "value outside its range"),
    ("PERIOD", "Tss + Tsd must equal T"),
    ("SAMPLE_PERIOD", "T must be a whole number of microseconds per sample (T_us divisible by samples_per_step)"),
    ("PHASE_GRID", "Tsd must be a whole number of sample periods (support phases start on a sample)"),
    ("FEET_OVERLAP", "Lcp must be at least half the sole width (the soles would overlap)"),
    ("FP_LCP", "Fp must be at least Lcp (the swing foot must not swing towards the other leg)"),
    ("HC_REACH", "Hc: the support leg cannot reach the floor (too high) or bend that far (too low)"),
    ("EP_REACH", "Ep: the swing leg cannot lift the foot that high at this hip height"),
)
RULE_INDEX = {name: i for i, (name, _) in enumerate(GAIT_RULES)}


@dataclass(frozen=True)
class ParamSpec:
    name: str
    group: str
    index: int
    unit: str
    min: float
    max: float
    default: float
    description: str
    c_name: str
    c_type: str
    c_scale: float
    integer: bool
    firmware_max: float | None = None   # the firmware accepts at most this (None: up to max)

    def to_c(self, value: float) -> int:
        return int(round(value * self.c_scale))

    def from_c(self, c: int) -> float:
        return c / self.c_scale if not self.integer else int(c)

    @property
    def c_min(self) -> int:
        return self.to_c(self.min)

    @property
    def c_max(self) -> int:
        return self.to_c(self.max)


class ParamError(ValueError):
    """A rejected parameter: names the group, field, value and allowed range (user units)."""

    def __init__(self, group: str, field: str, value: Any, lo: Any, hi: Any, unit: str = "",
                 reason: str = "value outside its range", rule: str = "RANGE"):
        self.group, self.field, self.value, self.lo, self.hi = group, field, value, lo, hi
        self.unit, self.reason, self.rule = unit, reason, rule
        u = f" {unit}" if unit and unit != "1" else ""
        super().__init__(f"{group}.{field} = {_fmt(value)}{u} is not allowed: allowed range "
                         f"{_fmt(lo)}..{_fmt(hi)}{u} ({reason})")


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def params_toml_text() -> str:
    return resources.files("marcha").joinpath("data/params.toml").read_text(encoding="utf-8")


def load_specs(text: str | None = None) -> dict[str, tuple[ParamSpec, ...]]:
    d = tomllib.loads(text if text is not None else params_toml_text())
    out = {}
    for group in GROUPS:
        specs = []
        for i, (name, e) in enumerate(d.get(group, {}).items()):
            integer = bool(e.get("integer", False))
            s = ParamSpec(name=name, group=group, index=i, unit=str(e["unit"]), min=e["min"], max=e["max"],
                          default=e["default"], description=str(e["description"]), c_name=str(e["c_name"]),
                          c_type=str(e["c_type"]), c_scale=float(e["c_scale"]), integer=integer,
                          firmware_max=e.get("firmware_max"))
            if s.firmware_max is not None and not s.min <= s.firmware_max <= s.max:
                raise ValueError(f"params.toml: {group}.{name}: need min <= firmware_max <= max")
            if s.c_type not in C_TYPES:
                raise ValueError(f"params.toml: {group}.{name}: c_type {s.c_type!r} not in {sorted(C_TYPES)}")
            _, tlo, thi = C_TYPES[s.c_type]
            if not (tlo <= s.c_min <= s.to_c(s.default) <= s.c_max <= thi):
                raise ValueError(f"params.toml: {group}.{name}: need {tlo} <= min <= default <= max <= {thi} "
                                 f"in C units")
            specs.append(s)
        out[group] = tuple(specs)
    return out


SPECS = load_specs()


def _make_class(cls_name: str, group: str):
    fields = [(s.name, int if s.integer else float, dataclasses.field(default=s.default)) for s in SPECS[group]]

    def c_values(self) -> dict[str, int]:
        """The C struct's integer fields, by C name."""
        return {s.c_name: s.to_c(getattr(self, s.name)) for s in SPECS[group]}

    def replace(self, **kw):
        return dataclasses.replace(self, **kw)

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    ns = {"c_values": c_values, "replace": replace, "as_dict": as_dict, "GROUP": group,
          "__doc__": f"Parameters of the group [{group}] of data/params.toml (user units; see docs/gait.md)."}
    return dataclasses.make_dataclass(cls_name, fields, namespace=ns, frozen=True)


GaitParams = _make_class("GaitParams", "gait")
GaParams = _make_class("GaParams", "ga")
GaitParams.__module__ = GaParams.__module__ = __name__
CLASSES = {"gait": GaitParams, "ga": GaParams}


# ---------------------------------------------------------------- leg-reach constants (from the model)
@dataclass(frozen=True)
class Reach:
    """Leg geometry the reach rules use, um, derived from data/robot.toml via the model."""
    hip_pitch_drop_um: int     # hip pitch axis below the hip centre
    hip_half_width_um: int     # lateral offset of the hip pitch axis (and of the zero-pose sole)
    ankle_height_um: int       # sole point below the ankle pitch axis
    reach_max_um: int          # largest hip-pitch-axis to ankle-pitch-axis distance over the knee range
    reach_min_um: int          # smallest (knee at its flexion limit)


def leg_reach(robot: Robot = ROBOT) -> Reach:
    f = model.leg_frames(model.RIGHT, np.zeros(5), robot=robot)
    q3 = np.radians(np.linspace(robot.joint_min_deg[2], robot.joint_max_deg[2], 2001))
    d = [np.linalg.norm(model.leg_frames(model.RIGHT, [0, 0, a, 0, 0], robot=robot)[7][:3, 3] -
                        model.leg_frames(model.RIGHT, [0, 0, a, 0, 0], robot=robot)[3][:3, 3]) for a in q3]
    return Reach(hip_pitch_drop_um=int(round(-f[3][2, 3] * 1000)),
                 hip_half_width_um=int(round(-f[3][1, 3] * 1000)),
                 ankle_height_um=int(round((f[8][2, 3] - f[9][2, 3]) * 1000)),
                 reach_max_um=int(math.floor(max(d) * 1000)),
                 reach_min_um=int(math.ceil(min(d) * 1000)))


REACH = leg_reach()


# ---------------------------------------------------------------- validation
def _spec(group: str, name: str) -> ParamSpec:
    return next(s for s in SPECS[group] if s.name == name)


def check_range(group: str, values: dict[str, Any]) -> None:
    """Range and type of every field, in field order; raises ParamError on the first bad one."""
    for s in SPECS[group]:
        v = values[s.name]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (isinstance(v, float) and not math.isfinite(v)):
            raise ParamError(group, s.name, v, s.min, s.max, s.unit, "not a number")
        if s.integer and v != int(v):
            raise ParamError(group, s.name, v, s.min, s.max, s.unit, "must be a whole number")
        if not s.min <= v <= s.max:
            raise ParamError(group, s.name, v, s.min, s.max, s.unit)


def gait_rule_limits(c: dict[str, int], reach: Reach = REACH, sole_width_um: int | None = None):
    """Evaluate the cross-field rules on the C integers (same arithmetic as gait_params.c).

    Returns None when all hold, else (rule name, field name, c value, c lo, c hi)."""
    sw = int(round((ROBOT.sole_width_mm if sole_width_um is None else sole_width_um / 1000) * 1000))
    t, tss, tsd, n = c["t_us"], c["tss_us"], c["tsd_us"], c["samples_per_step"]
    if tss + tsd != t:
        return "PERIOD", "Tsd", tsd, t - tss, t - tss
    if t % n != 0:
        return "SAMPLE_PERIOD", "samples_per_step", n, _spec("gait", "samples_per_step").c_min, \
            _spec("gait", "samples_per_step").c_max
    dt = t // n
    if tsd % dt != 0:
        lo = (tsd // dt) * dt
        return "PHASE_GRID", "Tsd", tsd, lo, lo + dt
    if 2 * c["lcp_um"] < sw:
        return "FEET_OVERLAP", "Lcp", c["lcp_um"], (sw + 1) // 2, _spec("gait", "Lcp").c_max
    if c["fp_um"] < c["lcp_um"]:
        return "FP_LCP", "Fp", c["fp_um"], c["lcp_um"], _spec("gait", "Fp").c_max
    hc, ec, ep = c["hc_um"], c["ec_um"], c["ep_um"]
    dx = max(abs(c["dcp_um"]), abs(c["dcp_um"] + c["lp_um"] // 2))
    dy = max(abs(c["lcp_um"] - reach.hip_half_width_um), abs(c["lcp_um"] - c["fc_um"] - reach.hip_half_width_um))
    legs = reach.hip_pitch_drop_um + reach.ankle_height_um
    h2 = reach.reach_max_um ** 2 - dx * dx - dy * dy
    hc_hi = (math.isqrt(h2) if h2 > 0 else 0) + legs - max(ec, 0)
    hc_lo = reach.reach_min_um + legs - min(ec, 0)
    if not hc_lo <= hc <= hc_hi:
        return "HC_REACH", "Hc", hc, hc_lo, hc_hi
    ep_hi = hc + min(ec, 0) - legs - reach.reach_min_um
    if ep > ep_hi:
        return "EP_REACH", "Ep", ep, 0, ep_hi
    return None


def check_gait(p) -> None:
    """Raise ParamError unless every gait field is in range and the cross-field rules hold."""
    check_range("gait", p.as_dict() if hasattr(p, "as_dict") else p)
    values = p.as_dict() if hasattr(p, "as_dict") else p
    c = {s.c_name: s.to_c(values[s.name]) for s in SPECS["gait"]}
    bad = gait_rule_limits(c)
    if bad:
        rule, field, v, lo, hi = bad
        s = _spec("gait", field)
        raise ParamError("gait", field, values[field], s.from_c(lo), s.from_c(hi), s.unit,
                         GAIT_RULES[RULE_INDEX[rule]][1], rule)


def check_ga(p) -> None:
    check_range("ga", p.as_dict() if hasattr(p, "as_dict") else p)


CHECKS = {"gait": check_gait, "ga": check_ga}


def make(group: str, values: dict[str, Any] | None = None):
    """Build and validate a parameter object of a group from defaults plus ``values``."""
    values = dict(values or {})
    known = {s.name for s in SPECS[group]}
    for k in values:
        if k not in known:
            raise ParamError(group, k, values[k], "-", "-", "", f"unknown field; known: {', '.join(sorted(known))}",
                             "UNKNOWN")
    full = {s.name: values.get(s.name, s.default) for s in SPECS[group]}
    CHECKS[group](full)
    cast = {s.name: (int(full[s.name]) if s.integer else float(full[s.name])) for s in SPECS[group]}
    return CLASSES[group](**cast)


@dataclass(frozen=True)
class ParamSet:
    gait: Any
    ga: Any


def default_params() -> ParamSet:
    return ParamSet(gait=GaitParams(), ga=GaParams())


# ---------------------------------------------------------------- parameter files (the one loader)
FILE_GROUPS = ("gait", "ga", "app")    # tables of a parameter file; [app] = protocol.toml's app group
MAX_FILE_BYTES = 1 << 20


class ParamFileError(ParamError):
    """The file as a whole is unusable (unreadable, not TOML/JSON, unknown group); `field` names
    what (the file or the group) and the message says why, without the file name."""

    def __init__(self, field: str, message: str, rule: str = "FILE"):
        ValueError.__init__(self, message)
        self.group, self.field, self.value, self.lo, self.hi = "file", field, None, "-", "-"
        self.unit, self.reason, self.rule = "", message, rule


def app_param_specs() -> list[dict]:
    """The [app] table's fields: the firmware application group of data/protocol.toml."""
    from .link import PROTOCOL
    return list(PROTOCOL.app_params)


def check_app_table(values: dict[str, Any]) -> dict[str, int]:
    """Validate an [app] table (whole numbers in range; missing fields take their defaults)."""
    specs = {a["name"]: a for a in app_param_specs()}
    for k in values:
        if k not in specs:
            raise ParamError("app", k, values[k], "-", "-", "", f"unknown field; known: {', '.join(specs)}",
                             "UNKNOWN")
    out = {}
    for name, a in specs.items():
        v = values.get(name, a["default"])
        unit = a.get("unit", "")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (isinstance(v, float) and
                                                                      (not math.isfinite(v) or v != int(v))):
            raise ParamError("app", name, v, a["min"], a["max"], unit, "must be a whole number", "TYPE")
        if not a["min"] <= v <= a["max"]:
            raise ParamError("app", name, v, a["min"], a["max"], unit)
        out[name] = int(v)
    return out


def parse_param_tables(d: Any) -> tuple[ParamSet, dict[str, int]]:
    """A parameter file's decoded tables -> (ParamSet, validated [app] values)."""
    if not isinstance(d, dict):
        raise ParamFileError("file", f"the top level must be a table of groups ({', '.join(FILE_GROUPS)})")
    for g, v in d.items():
        if g not in FILE_GROUPS:
            raise ParamFileError(g, f"unknown group [{g}]; known: {', '.join(FILE_GROUPS)}", "UNKNOWN")
        if not isinstance(v, dict):
            raise ParamFileError(g, f"{g} must be a table [{g}] of fields, got {v!r}")
    ps = ParamSet(gait=make("gait", d.get("gait")), ga=make("ga", d.get("ga")))
    return ps, check_app_table(d.get("app", {}))


def loads_param_tables(text: str, source: str = "<string>", fmt: str = "toml") -> tuple[ParamSet, dict[str, int]]:
    """Parse a parameter file's text (fmt "toml" or "json")."""
    if fmt == "json":
        try:
            d = json.loads(text)
        except json.JSONDecodeError as e:
            raise ParamFileError(source, f"not valid JSON: {e}", "JSON") from None
    else:
        try:
            d = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise ParamFileError(source, f"not valid TOML: {e}", "TOML") from None
    return parse_param_tables(d)


def load_param_tables(path: str | Path) -> tuple[ParamSet, dict[str, int]]:
    """THE parameter file loader of every command (plan, optimize, sweep, upload, walk, demo, params
    --check): TOML, or JSON when the name ends in .json, with [gait], [ga] and [app] tables, all
    optional (a missing field takes its default); everything is validated. Raises ParamError."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise ParamFileError(str(path), f"cannot read: {e.strerror or e}", "IO") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ParamFileError(str(path), f"{len(raw)} bytes; a parameter file is at most 1 MiB", "SIZE")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ParamFileError(str(path), f"not UTF-8 text: {e}", "TEXT") from None
    return loads_param_tables(text, str(path), "json" if path.suffix.lower() == ".json" else "toml")


def loads_params(text: str, source: str = "<string>") -> ParamSet:
    """Parse a parameter file's TOML text; the [gait] and [ga] groups (an [app] table is validated
    and not returned: the offline commands do not use it). Raises ParamError if bad."""
    return loads_param_tables(text, source)[0]


def load_params(path: str | Path | None = None) -> ParamSet:
    """The [gait]/[ga] parameters of a file (see load_param_tables), or the defaults for None."""
    if path is None:
        return default_params()
    return load_param_tables(path)[0]


# ---------------------------------------------------------------- C generators
NOTE = "GENERATED by `python -m marcha.codegen` from host/marcha/data/params.toml: do not edit."


def _c_literal(s: ParamSpec, v: int) -> str:
    return f"{v}u" if s.c_type != "int32" else (str(v) if v > -2 ** 31 else "(-2147483647 - 1)")


def _struct(group: str, tname: str) -> str:
    lines = []
    for s in SPECS[group]:
        lines.append(f"    {C_TYPES[s.c_type][0]} {s.c_name};  /* {s.name}: {s.description} "
                     f"[{_fmt(s.min)}..{_fmt(s.max)} {s.unit}, x{_fmt(s.c_scale)}] */")
    return "typedef struct {\n" + "\n".join(lines) + f"\n}} {tname};\n"


def _enum(group: str, prefix: str) -> str:
    lines = [f"    {prefix}_{s.name.upper()} = {s.index}," for s in SPECS[group]]
    lines.append(f"    {prefix}_COUNT = {len(SPECS[group])}")
    return "enum {\n" + "\n".join(lines) + "\n};\n"


def _firmware_max_defines() -> str:
    """#define GAIT_P_<NAME>_FIRMWARE_MAX (C units) for every field with a firmware_max."""
    lines = ["/* the firmware's own limits (firmware_max of data/params.toml; below max: the host's offline",
             " * commands may go further, `marcha upload` may not) */"]
    for g, prefix in (("gait", "GAIT_P"), ("ga", "GAIT_GA_P")):
        for s in SPECS[g]:
            if s.firmware_max is not None:
                lines.append(f"#define {prefix}_{s.name.upper()}_FIRMWARE_MAX {_c_literal(s, s.to_c(s.firmware_max))}"
                             f"  /* {s.name}, {s.unit} */")
    return "\n".join(lines) + "\n"


def check_firmware_limits(ps: ParamSet) -> None:
    """Raise ParamError for a value the definition allows but the firmware does not (firmware_max):
    what `marcha upload` checks before sending anything."""
    for g in ("gait", "ga"):
        obj = getattr(ps, g)
        for s in SPECS[g]:
            v = getattr(obj, s.name)
            if s.firmware_max is not None and v > s.firmware_max:
                raise ParamError(g, s.name, v, s.min, s.firmware_max, s.unit,
                                 f"the firmware takes at most {_fmt(s.firmware_max)}; "
                                 f"the offline commands allow up to {_fmt(s.max)}", "FIRMWARE")


def _default_init(group: str) -> str:
    return "{ " + ", ".join(_c_literal(s, s.to_c(s.default)) for s in SPECS[group]) + " }"


def gen_params_header(robot: Robot = ROBOT) -> str:
    rules = "\n".join(f"    GAIT_RULE_{n} = {i},  /* {d} */" for i, (n, d) in enumerate(GAIT_RULES))
    r = REACH
    return f"""/* {NOTE} */
/* gait_params: the gait reference (spec 2) and optimizer (spec 3) parameters in their C
 * representation, the descriptor tables for range checks and the validator the firmware applies
 * to parameters the host uploads. Units are in the field names (um, us, mdeg, mpct = 0.001 %,
 * q16 = 1/65536). The rules and ranges are those of host/marcha/params.py (same integers). */
#ifndef GAIT_PARAMS_H
#define GAIT_PARAMS_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {{
#endif

{_struct("gait", "gait_params_t")}
{_struct("ga", "gait_ga_params_t")}
/* field indices (the order of data/params.toml; GAIT_GA_P_* for the [ga] group) */
{_enum("gait", "GAIT_P")}
{_enum("ga", "GAIT_GA_P")}
#define GAIT_PARAMS_DEFAULT_INIT {_default_init("gait")}
#define GAIT_GA_PARAMS_DEFAULT_INIT {_default_init("ga")}
{_firmware_max_defines()}

typedef enum {{ PARAM_I32 = 0, PARAM_U16 = 1, PARAM_U32 = 2 }} param_type_t;

/* One field: its name as in data/params.toml, where it lives in the struct, its allowed range in
 * the C unit. */
typedef struct {{
    const char *name;
    const char *c_name;
    uint16_t offset;
    uint8_t type;        /* param_type_t */
    int64_t min, max;
}} param_desc_t;

extern const param_desc_t GAIT_PARAM_DESC[GAIT_P_COUNT];
extern const param_desc_t GAIT_GA_PARAM_DESC[GAIT_GA_P_COUNT];

/* why a parameter set was rejected */
typedef enum {{
{rules}
}} gait_rule_t;

typedef enum {{ PARAM_OK = 0, PARAM_E_RANGE = 1, PARAM_E_RULE = 2 }} param_status_t;

/* A rejection: the field index (GAIT_P_* / GAIT_GA_P_*), its value and the allowed range, all in the
 * field's C unit, and the rule (GAIT_RULE_RANGE for a plain range check). */
typedef struct {{
    uint16_t field;
    uint8_t rule;
    int64_t value, min, max;
}} param_error_t;

/* leg geometry of the reach rules, um (derived from data/robot.toml through the model) */
#define GAIT_HIP_PITCH_DROP_UM {r.hip_pitch_drop_um}
#define GAIT_HIP_HALF_WIDTH_UM {r.hip_half_width_um}
#define GAIT_ANKLE_HEIGHT_UM {r.ankle_height_um}
#define GAIT_REACH_MAX_UM {r.reach_max_um}
#define GAIT_REACH_MIN_UM {r.reach_min_um}
#define GAIT_SOLE_WIDTH_UM {int(round(robot.sole_width_mm * 1000))}

/* Read field i of a struct described by desc as int64. */
int64_t param_get(const void *params, const param_desc_t *desc);

/* Range of every field, then (gait only) the cross-field rules in GAIT_RULE order.
 * Return PARAM_OK, or PARAM_E_RANGE / PARAM_E_RULE with *err filled (err may be NULL). */
param_status_t gait_params_check(const gait_params_t *p, param_error_t *err);
param_status_t gait_ga_params_check(const gait_ga_params_t *p, param_error_t *err);

#ifdef __cplusplus
}}
#endif

#endif /* GAIT_PARAMS_H */
"""


def _desc_rows(group: str, tname: str) -> str:
    return "\n".join(f'    {{ "{s.name}", "{s.c_name}", (uint16_t)offsetof({tname}, {s.c_name}), '
                     f'{C_TYPE_CODE[s.c_type]}, {s.c_min}, {s.c_max} }},' for s in SPECS[group])


def gen_params_table() -> str:
    return f"""/* {NOTE} */
#include <stddef.h>

#include "gait_params.h"

const param_desc_t GAIT_PARAM_DESC[GAIT_P_COUNT] = {{
{_desc_rows("gait", "gait_params_t")}
}};

const param_desc_t GAIT_GA_PARAM_DESC[GAIT_GA_P_COUNT] = {{
{_desc_rows("ga", "gait_ga_params_t")}
}};
"""


def check_c(group: str, c: dict[str, int]):
    """The C validator's verdict on C integers: None, or (status, field index, rule index, value, lo, hi)
    with status 1 = range, 2 = rule (param_status_t)."""
    for s in SPECS[group]:
        if not s.c_min <= c[s.c_name] <= s.c_max:
            return 1, s.index, 0, c[s.c_name], s.c_min, s.c_max
    if group != "gait":
        return None
    bad = gait_rule_limits(c)
    if bad is None:
        return None
    rule, field, v, lo, hi = bad
    return 2, _spec("gait", field).index, RULE_INDEX[rule], v, lo, hi


def params_vector_cases():
    """(group, C integer dict) cases: defaults, every field just outside its range, every rule broken."""
    cases = []
    for group in GROUPS:
        d = CLASSES[group]().c_values()
        cases.append((group, dict(d)))
        for s in SPECS[group]:
            _, tlo, thi = C_TYPES[s.c_type]
            for v in (s.c_min - 1, s.c_max + 1, s.c_min, s.c_max):
                if tlo <= v <= thi:
                    cases.append((group, {**d, s.c_name: v}))
    g = GaitParams().c_values()
    cases += [("gait", {**g, "tsd_us": g["tsd_us"] + 20000}),                       # PERIOD
              ("gait", {**g, "samples_per_step": 7}),                               # SAMPLE_PERIOD
              ("gait", {**g, "tsd_us": 310000, "tss_us": 690000}),                  # PHASE_GRID
              ("gait", {**g, "lcp_um": 29000, "fp_um": 40000}),                     # FEET_OVERLAP
              ("gait", {**g, "fp_um": g["lcp_um"] - 1}),                            # FP_LCP
              ("gait", {**g, "hc_um": 222000}),                                     # HC_REACH high
              ("gait", {**g, "hc_um": 160000, "ep_um": 0}),                         # HC_REACH low
              ("gait", {**g, "lp_um": 120000, "fc_um": 60000}),                     # HC_REACH lateral+forward
              ("gait", {**g, "ep_um": 45000}),                                      # EP_REACH
              ("gait", {**g, "ec_um": -15000, "ep_um": 30000})]                     # EP_REACH with bob
    return cases


def gen_params_vectors() -> str:
    rows = {g: [] for g in GROUPS}
    for group, c in params_vector_cases():
        r = check_c(group, c)
        st, field, rule, v, lo, hi = r if r else (0, 0, 0, 0, 0, 0)
        init = ", ".join(_c_literal(s, c[s.c_name]) for s in SPECS[group])
        rows[group].append(f"    {{ {{ {init} }}, {st}, {field}, {rule}, {v}, {lo}, {hi} }},")
    return f"""/* {NOTE} */
/* Parameter sets and the verdict of the Python validator (marcha.params.check_c) on them. */
#ifndef GAIT_PARAMS_VECTORS_H
#define GAIT_PARAMS_VECTORS_H

#include "gait_params.h"

typedef struct {{
    gait_params_t p;
    int status, field, rule;
    int64_t value, min, max;
}} gait_params_vector_t;

typedef struct {{
    gait_ga_params_t p;
    int status, field, rule;
    int64_t value, min, max;
}} gait_ga_params_vector_t;

static const gait_params_vector_t GAIT_PARAMS_VECTORS[] = {{
{chr(10).join(rows["gait"])}
}};
#define GAIT_PARAMS_VECTOR_COUNT (sizeof GAIT_PARAMS_VECTORS / sizeof GAIT_PARAMS_VECTORS[0])

static const gait_ga_params_vector_t GAIT_GA_PARAMS_VECTORS[] = {{
{chr(10).join(rows["ga"])}
}};
#define GAIT_GA_PARAMS_VECTOR_COUNT (sizeof GAIT_GA_PARAMS_VECTORS / sizeof GAIT_GA_PARAMS_VECTORS[0])

#endif /* GAIT_PARAMS_VECTORS_H */
"""


GENERATED = {
    "lib/gait_params/include/gait_params.h": gen_params_header,
    "lib/gait_params/src/gait_params_table.c": gen_params_table,
    "test/vectors/gait_params_vectors.h": gen_params_vectors,
}


def gen_params_doc() -> str:
    """docs/gait_params.md: the parameter table, straight from data/params.toml."""
    out = [f"<!-- {NOTE} -->", "# Parameters (generated from `host/marcha/data/params.toml`)", "",
           "User units are what a `--params` TOML file and the Python classes use; the C field stores "
           "`round(value * scale)`. Cross-field rules: see docs/gait.md.", ""]
    for group, title in (("gait", "`[gait]`: gait reference (spec 2), `GaitParams` / `gait_params_t`"),
                         ("ga", "`[ga]`: optimizer (spec 3), `GaParams` / `gait_ga_params_t`")):
        out += [f"## {title}", "", "| # | name | unit | min | max | default | C field | scale | description |",
                "|---|---|---|---|---|---|---|---|---|"]
        for s in SPECS[group]:
            out.append(f"| {s.index} | `{s.name}` | {s.unit} | {_fmt(s.min)} | {_fmt(s.max)} | {_fmt(s.default)} | "
                       f"`{s.c_name}` ({s.c_type}) | {_fmt(s.c_scale)} | {s.description} |")
        out.append("")
    out += ["## Cross-field rules (`gait_rule_t`)", "", "| # | rule | meaning |", "|---|---|---|"]
    out += [f"| {i} | `GAIT_RULE_{n}` | {d} |" for i, (n, d) in enumerate(GAIT_RULES)]
    return "\n".join(out) + "\n"


GENERATED["docs/gait_params.md"] = gen_params_doc
