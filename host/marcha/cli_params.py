"""Parameter files of the host commands: `marcha params`, and the loader `marcha upload` uses.

A parameter file is TOML (or JSON with the same structure) with up to three tables, all optional;
a missing field takes its default:

- ``[gait]`` and ``[ga]``: the gait reference and optimizer parameters, in the user units of the
  one definition ``host/marcha/data/params.toml`` (validated by ``marcha.params``, ranges and
  cross-field rules);
- ``[app]``: the firmware application parameters of ``host/marcha/data/protocol.toml``
  (``link_timeout_ms``, ...), integers.

``marcha params --defaults`` prints the default file, with each field's unit, range and meaning;
``host/examples/default.toml`` is that output (a test keeps it from going stale).
"""
from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import click

from .cli_common import CliError

GROUP_ORDER = ("gait", "ga", "app")     # the wire group index of SET_PARAMS / GET_PARAMS


@dataclass(frozen=True)
class ParamFile:
    source: str
    params: Any                       # marcha.params.ParamSet
    app: dict[str, int]

    def wire_values(self) -> dict[str, list[int]]:
        """The integers SET_PARAMS carries per group, in definition order (C units)."""
        from . import params as P
        out = {}
        for g in ("gait", "ga"):
            obj = getattr(self.params, g)
            out[g] = [s.to_c(getattr(obj, s.name)) for s in P.SPECS[g]]
        out["app"] = [self.app[a["name"]] for a in app_specs()]
        return out


def app_specs() -> list[dict]:
    from .link import PROTOCOL
    return list(PROTOCOL.app_params)


def field_names(group: str) -> list[str]:
    from . import params as P
    if group == "app":
        return [a["name"] for a in app_specs()]
    return [s.name for s in P.SPECS[group]]


def _check_app(values: dict[str, Any], source: str) -> dict[str, int]:
    specs = {a["name"]: a for a in app_specs()}
    for k in values:
        if k not in specs:
            raise CliError(f"{source}: app.{k}: unknown field; known: {', '.join(specs)}")
    out = {}
    for name, a in specs.items():
        v = values.get(name, a["default"])
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (isinstance(v, float) and
                                                                      (not math.isfinite(v) or v != int(v))):
            raise CliError(f"{source}: app.{name} = {v!r} {a.get('unit', '')} is not allowed: allowed range "
                           f"{a['min']}..{a['max']} {a.get('unit', '')} (must be a whole number)")
        if not a["min"] <= v <= a["max"]:
            raise CliError(f"{source}: app.{name} = {v} {a.get('unit', '')} is not allowed: allowed range "
                           f"{a['min']}..{a['max']} {a.get('unit', '')} (value outside its range)")
        out[name] = int(v)
    return out


def parse_param_data(d: Any, source: str) -> ParamFile:
    from . import params as P
    if not isinstance(d, dict):
        raise CliError(f"{source}: the top level must be a table of groups ({', '.join(GROUP_ORDER)})")
    for g, v in d.items():
        if g not in GROUP_ORDER:
            raise CliError(f"{source}: unknown group [{g}]; known: {', '.join(GROUP_ORDER)}")
        if not isinstance(v, dict):
            raise CliError(f"{source}: {g} must be a table [{g}] of fields, got {v!r}")
    try:
        ps = P.ParamSet(gait=P.make("gait", d.get("gait")), ga=P.make("ga", d.get("ga")))
    except P.ParamError as e:
        raise CliError(f"{source}: {e}") from None
    return ParamFile(source, ps, _check_app(d.get("app", {}), source))


def load_param_file(path: str | Path) -> ParamFile:
    """Read and validate a whole parameter file; any problem raises CliError naming file and field."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise CliError(f"{path}: cannot read: {e.strerror or e}") from None
    if len(raw) > 1 << 20:
        raise CliError(f"{path}: {len(raw)} bytes; a parameter file is at most 1 MiB")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise CliError(f"{path}: not UTF-8 text: {e}") from None
    if path.suffix.lower() == ".json":
        try:
            d = json.loads(text)
        except json.JSONDecodeError as e:
            raise CliError(f"{path}: not valid JSON: {e}") from None
    else:
        try:
            d = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise CliError(f"{path}: not valid TOML: {e}") from None
    return parse_param_data(d, str(path))


def defaults_param_file() -> ParamFile:
    from . import params as P
    return ParamFile("defaults", P.default_params(), {a["name"]: int(a["default"]) for a in app_specs()})


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        r = repr(v)
        return r if ("." in r or "e" in r or "inf" in r or "nan" in r) else r + ".0"
    return json.dumps(v)


def _num(v: Any) -> str:
    return str(v) if isinstance(v, int) else f"{v:g}"


def to_toml(pf: ParamFile, header: str | None = None, app_commented: bool = False) -> str:
    """A parameter file as commented TOML (every field, its unit, range and meaning).

    app_commented: write the [app] table as comments, so the file also suits the offline commands
    (`marcha plan/optimize/sweep` read [gait] and [ga] only); uncomment it to upload it."""
    from . import params as P
    lines = []
    if header:
        lines += [f"# {l}".rstrip() for l in header.splitlines()] + [""]
    for g in ("gait", "ga"):
        lines.append(f"[{g}]")
        obj = getattr(pf.params, g)
        for s in P.SPECS[g]:
            val = _toml_value(getattr(obj, s.name))
            unit = "" if s.unit == "1" else f" {s.unit}"
            lines.append(f"{s.name + ' = ' + val:<30} # {_num(s.min)}..{_num(s.max)}{unit}: {s.description}")
        lines.append("")
    c = "# " if app_commented else ""
    if app_commented:
        lines.append("# The firmware application group: for `marcha upload` only (uncomment to set it).")
    lines.append(f"{c}[app]")
    for a in app_specs():
        lines.append(f"{c}{a['name'] + ' = ' + str(pf.app[a['name']]):<30} # {a['min']}..{a['max']} {a.get('unit', '')}: "
                     f"{a.get('doc', '')}".rstrip())
    return "\n".join(lines) + "\n"


DEFAULTS_HEADER = """marcha default parameters: the firmware's defaults (data/params.toml, data/protocol.toml).
Written by `marcha params --defaults`; every field is optional (a missing one takes its default).
Units: mm, s, deg, % as noted; ranges inclusive. Upload with `marcha upload FILE --port P`."""


def defaults_toml() -> str:
    return to_toml(defaults_param_file(), DEFAULTS_HEADER, app_commented=True)


@click.command("params")
@click.option("--defaults", "show_defaults", is_flag=True, help="print the default parameter file (TOML)")
@click.option("--check", "check_path", type=click.Path(dir_okay=False),
              help="validate a parameter file (TOML or JSON) and print it with every field filled in")
def params_cmd(show_defaults: bool, check_path: str | None) -> None:
    """Print the default parameter file, or check one; both offline.

    Example: marcha params --defaults > my.toml; edit; marcha params --check my.toml
    """
    if show_defaults == bool(check_path):
        raise CliError("give exactly one of --defaults or --check FILE", 2)
    if show_defaults:
        click.echo(defaults_toml(), nl=False)
        return
    pf = load_param_file(check_path)
    click.echo(to_toml(pf, f"{check_path}: valid; every field shown (defaults filled in)"), nl=False)
