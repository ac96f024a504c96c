"""Parameter files of the host commands: `marcha params`, and the CliError face of THE loader
(marcha.params.load_param_tables) that `marcha upload/walk/demo` and `marcha plan/optimize/sweep` share.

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

    def check_firmware(self) -> "ParamFile":
        """Refuse (CliError naming file, field, value, range) what the firmware does not take although
        the definition allows it (firmware_max of data/params.toml); returns self."""
        from . import params as P
        try:
            P.check_firmware_limits(self.params)
        except P.ParamError as e:
            raise CliError(f"{self.source}: {e}") from None
        return self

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


def parse_param_data(d: Any, source: str) -> ParamFile:
    """Decoded tables -> ParamFile (marcha.params.parse_param_tables); errors name the source."""
    from . import params as P
    try:
        ps, app = P.parse_param_tables(d)
    except P.ParamError as e:
        raise CliError(f"{source}: {e}") from None
    return ParamFile(source, ps, app)


def load_param_file(path: str | Path) -> ParamFile:
    """Read and validate a whole parameter file with THE loader, marcha.params.load_param_tables
    (the one `marcha plan/optimize/sweep` use too); any problem raises CliError naming file and field."""
    from . import params as P
    try:
        ps, app = P.load_param_tables(path)
    except P.ParamError as e:
        raise CliError(f"{path}: {e}") from None
    return ParamFile(str(path), ps, app)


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

    app_commented: write the [app] table as comments (every command reads an [app] table: the
    offline ones validate it and do not use it)."""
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
    return to_toml(defaults_param_file(), DEFAULTS_HEADER)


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
