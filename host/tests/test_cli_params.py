"""`marcha params` and the parameter-file loader of `marcha upload` (offline)."""
import json
import tomllib
from pathlib import Path

import pytest
from click.testing import CliRunner

from marcha.gait import paramfile
from marcha.gait import params as P
from marcha.cli import main
from marcha.gait.paramfile import ParamFileRejected, defaults_toml, load_param_file
from marcha.device.protocol import PROTOCOL

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_example_default_is_the_current_defaults_output():
    text = (EXAMPLES / "default.toml").read_text()
    assert text == defaults_toml(), "host/examples/default.toml is stale: marcha params --defaults > host/examples/default.toml"


def test_defaults_output_parses_to_every_definition_default():
    r = CliRunner().invoke(main, ["params", "--defaults"])
    assert r.exit_code == 0, r.output
    d = tomllib.loads(r.output)
    for g in P.GROUPS:
        assert list(d[g]) == [s.name for s in P.SPECS[g]]
        for s in P.SPECS[g]:
            assert d[g][s.name] == s.default and type(d[g][s.name]) is (int if s.integer else float), s.name
    # every command reads it; the calibration fields (measured on the robot) are comments: uploading
    # the defaults keeps the robot's
    assert d["app"] == {a["name"]: a["default"] for a in PROTOCOL.app_params if not a.get("calibration")}
    assert [a["name"] for a in PROTOCOL.app_params if a.get("calibration")] == [f"sole_gain_{c}" for c in range(8)]
    assert all(f"# sole_gain_{c} = 1000" in r.output for c in range(8))
    assert paramfile.load_params(EXAMPLES / "default.toml") == P.default_params()      # plan/optimize too
    pf = load_param_file(EXAMPLES / "default.toml")
    assert pf.params == P.default_params()
    # the wire integers of the defaults are the C defaults (what the firmware boots with)
    assert pf.wire_values()["gait"] == list(P.default_params().gait.c_values().values())


@pytest.mark.parametrize("name", ["default.toml", "short_steps.toml", "quick.json"])
def test_every_example_validates(name):
    r = CliRunner().invoke(main, ["params", "--check", str(EXAMPLES / name)])
    assert r.exit_code == 0, r.output


def test_partial_file_fills_defaults_and_converts_units(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text("[gait]\nLp = 50.0\n[ga]\npop = 16\n[app]\nlog_every = 2\n")
    pf = load_param_file(p)
    w = pf.wire_values()
    names = [s.name for s in P.SPECS["gait"]]
    assert w["gait"][names.index("Lp")] == 50000                     # mm -> um
    assert w["gait"][names.index("T")] == 1_000_000                  # default 1 s -> us
    assert w["ga"][[s.name for s in P.SPECS["ga"]].index("pop")] == 16
    # link, ramp, log; servo margin, slope, punch; sag_ff, sag_fb; imu_tau_ms; the eight sole gains;
    # the balance layer (off) and its gains; the fall watch
    assert w["app"][:17] == [1000, 500, 2, 1, 16, 32, 100, 100, 2000] + [1000] * 8
    assert w["app"][17:] == [0, 20, 25, 20, 50, 45, 35, 60, 0, 0, 0, 0, 40, 150, 30]
    assert pf.calibration_unset() == [f"sole_gain_{c}" for c in range(8)]


@pytest.mark.parametrize("text, suffix, msg", [
    ("[gait]\nLp = 500.0\n", ".toml", "gait.Lp = 500 mm is not allowed: allowed range 0..120 mm"),
    ("[gait]\nTsd = 0.4\n", ".toml", "gait.Tsd = 0.4 s is not allowed"),               # Tss + Tsd != T
    ("[gait]\nLq = 1\n", ".toml", "unknown field"),
    ("[walk]\nk = 1\n", ".toml", "unknown group [walk]; known: gait, ga, app"),
    ("[ga]\npop = 2.5\n", ".toml", "ga.pop = 2.5"),
    ("[app]\nlog_every = 0\n", ".toml", "app.log_every = 0 instants is not allowed: allowed range 1..100 instants"),
    ("[app]\nlink_timeout = 3\n", ".toml", "app.link_timeout = 3 is not allowed: allowed range -..- (unknown field; known: link_timeout_ms"),
    ("[gait\nLp = 1\n", ".toml", "not valid TOML"),
    ('{"gait": {"k": 1}}', ".json", "gait.k = 1 steps is not allowed: allowed range 2..200 steps"),
    ('{"gait": ', ".json", "not valid JSON"),
    ('[1, 2]', ".json", "the top level must be a table"),
])
def test_bad_files_name_the_file_field_value_and_range(tmp_path, text, suffix, msg):
    p = tmp_path / f"bad{suffix}"
    p.write_text(text)
    with pytest.raises(ParamFileRejected) as e:
        load_param_file(p)
    assert str(e.value).startswith(str(p)) and msg in str(e.value)
    r = CliRunner().invoke(main, ["params", "--check", str(p)])
    assert r.exit_code == 1 and msg in r.output and len(r.output.strip().splitlines()) == 1


def test_params_needs_exactly_one_mode(tmp_path):
    r = CliRunner().invoke(main, ["params"])
    assert r.exit_code == 2 and "exactly one of --defaults or --check" in r.output
    r = CliRunner().invoke(main, ["params", "--check", str(tmp_path / "missing.toml")])
    assert r.exit_code == 1 and "cannot read" in r.output


def test_examples_suit_the_offline_commands_too():
    # (search_space.toml, search_fast.toml are `marcha search` space files, not parameter files: docs/search.md;
    # drive.txt is a `marcha drive --script` file: docs/usage.md)
    files = sorted(f for f in EXAMPLES.iterdir() if f.name not in ("search_space.toml", "search_fast.toml", "drive.txt"))
    assert {f.suffix for f in files} >= {".toml", ".json"}
    for f in files:
        ps = paramfile.load_params(f)                                 # marcha plan/optimize/sweep's reader
        assert ps == load_param_file(f).params                # marcha upload's: one loader, same result


def test_offline_commands_read_json_and_app_tables(tmp_path):
    """plan/optimize take every file upload takes: JSON, and an [app] table (validated, not used)."""
    from marcha.optimize import gait_run
    p = tmp_path / "p.toml"
    p.write_text("[gait]\nk = 3\n[app]\nlog_every = 2\n")
    assert paramfile.load_params(p).gait.k == 3
    assert gait_run.load_gait_refs(EXAMPLES / "quick.json")[0] == load_param_file(EXAMPLES / "quick.json").params
    r = CliRunner().invoke(main, ["plan", "--params", str(EXAMPLES / "quick.json"), "--out", str(tmp_path / "o")])
    assert r.exit_code == 0, r.output
    p.write_text("[gait]\nk = 3\n[app]\nlog_every = 0\n")     # the [app] table is validated all the same
    r = CliRunner().invoke(main, ["plan", "--params", str(p), "--out", str(tmp_path / "o2")])
    assert r.exit_code == 1 and "app.log_every = 0 instants is not allowed: allowed range 1..100" in r.output


@pytest.mark.parametrize("value,ok", [(0, True), (20, True), (60000, True), (5, False), (19, False), (60001, False)])
def test_app_link_timeout_follows_the_firmwares_rule(tmp_path, value, ok):
    """0 (off) or 20..60000: the rule of protocol.toml that hl_app_params_check is generated from."""
    f = tmp_path / "a.toml"
    f.write_text(f"[app]\nlink_timeout_ms = {value}\n")
    r = CliRunner().invoke(main, ["params", "--check", str(f)])
    assert (r.exit_code == 0) is ok, r.output
    if not ok:
        assert f"app.link_timeout_ms = {value} ms is not allowed" in r.output + (r.stderr or "")
        assert "0 (off) or 20..60000" in r.output + (r.stderr or "")


def test_seed_travels_as_its_uint32_bit_pattern(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("[ga]\nseed = 4294967295\n")
    pf = load_param_file(f)
    i = [s.name for s in P.SPECS["ga"]].index("seed")
    wire = pf.wire_values()["ga"][i]
    assert wire == -1                                          # fits SET_PARAMS's int32 (no struct.error)
    from marcha.device.codec import pack
    pack("STAGE_PARAMS", group=1, values=pf.wire_values()["ga"])
    assert paramfile.c_int("ga", i, wire) == 4294967295       # what `marcha info` shows
    assert paramfile.c_int("ga", i, 2 ** 31 - 1) == 2 ** 31 - 1


def test_upload_refuses_an_empty_file_unless_defaults(tmp_path):
    f = tmp_path / "empty.toml"
    f.write_text("# nothing set\n[gait]\n")
    assert load_param_file(f).fields_set == 0
    r = CliRunner().invoke(main, ["upload", str(f), "--port", "/dev/ttyMARCHA-none"])
    assert r.exit_code == 1 and "sets no field" in r.stderr and "--defaults" in r.stderr
    r = CliRunner().invoke(main, ["upload", str(f), "--defaults", "--port", "/dev/ttyMARCHA-none"])
    assert r.exit_code == 3                                    # accepted; then the port does not exist
    r = CliRunner().invoke(main, ["upload", "--port", "/dev/ttyMARCHA-none"])
    assert r.exit_code == 1 and "--defaults" in r.stderr


# ---------------------------------------------------------------- hostile files: nothing rounded, one line each
@pytest.mark.parametrize("text, suffix, msg", [
    ("[gait]\nk = 7.0\n", ".toml", "gait.k = 7.0 steps is not allowed: allowed range 2..200 steps (must be an integer "
                                   "(write 7, not 7.0))"),
    ('{"gait": {"k": 7.0}}', ".json", "gait.k = 7.0 steps is not allowed"),
    ("[ga]\npop = 16.0\n", ".toml", "ga.pop = 16.0 individuals is not allowed"),
    ("[app]\nlog_every = 2.0\n", ".toml", "app.log_every = 2.0 instants is not allowed: allowed range 1..100 instants "
                                          "(must be an integer (write 2, not 2.0))"),
    ("[gait]\nLp = 60.0004\n", ".toml", "gait.Lp = 60.0004 mm is not allowed: allowed range 0..120 mm (finer than the "
                                        "firmware's resolution of 0.001 mm (it would be rounded to 60 mm)"),
    ("[gait]\nT = 1.0000005\n", ".toml", "gait.T = 1.0000005 s is not allowed"),
    ('{"gait": {"k": [[[[1]]]]}}', ".json", "gait.k = a list steps is not allowed"),
    ("[gait]\nk = true\n", ".toml", "gait.k = true steps is not allowed"),
    ("[gait]\nLp = \"60\"\n", ".toml", "gait.Lp = '60' mm is not allowed"),
])
def test_integers_and_resolution_are_never_rounded_silently(tmp_path, text, suffix, msg):
    p = tmp_path / f"bad{suffix}"
    p.write_text(text)
    with pytest.raises(ParamFileRejected) as e:
        load_param_file(p)
    assert msg in str(e.value)
    r = CliRunner().invoke(main, ["params", "--check", str(p)])
    assert r.exit_code == 1 and msg in r.output and len(r.output.strip().splitlines()) == 1


def test_values_the_firmware_represents_are_accepted(tmp_path):
    """The resolution rule refuses only what would be rounded: an integer for a float field, a value
    on the C unit's grid, and the Q16 fields' decimal defaults (their documented rounding) load."""
    p = tmp_path / "ok.toml"
    p.write_text("[gait]\nLp = 60\nT = 1.0\nTss = 0.7\nLcp = 35.36\nmap_scale_q1 = 0.6931\n[app]\nlog_every = 2\n")
    w = load_param_file(p).wire_values()
    names = [s.name for s in P.SPECS["gait"]]
    assert w["gait"][names.index("Lp")] == 60000 and w["gait"][names.index("Lcp")] == 35360
    assert w["gait"][names.index("map_scale_q1")] == round(0.6931 * 65536)


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    for suffix, body in ((".toml", "[gait]\nk = 7\n"), (".json", '{"gait": {"k": 7}}')):
        p = tmp_path / f"bom{suffix}"
        p.write_bytes(b"\xef\xbb\xbf" + body.encode())
        pf = load_param_file(p)
        assert pf.params.gait.k == 7 and pf.fields_set == 1
        assert paramfile.load_params(p).gait.k == 7                  # the offline commands' reader too
        r = CliRunner().invoke(main, ["params", "--check", str(p)])
        assert r.exit_code == 0, r.output


@pytest.mark.parametrize("suffix, text", [
    (".json", "[" * 100_000),
    (".json", '{"gait": ' * 100_000),
    (".toml", "[gait]\nk = " + "[" * 100_000 + "\n"),
    (".toml", "x = " + "{a = " * 100_000 + "\n"),
])
def test_a_file_nested_past_the_parsers_depth_is_one_line(tmp_path, suffix, text):
    p = tmp_path / f"deep{suffix}"
    p.write_text(text)
    with pytest.raises(ParamFileRejected) as e:
        load_param_file(p)
    assert "nested too deeply to parse" in str(e.value)
    r = CliRunner().invoke(main, ["params", "--check", str(p)])
    assert r.exit_code == 1 and r.exception is None or isinstance(r.exception, SystemExit), r.exception
    assert len(r.output.strip().splitlines()) == 1 and "Traceback" not in r.output, r.output
    assert "nested too deeply" in r.output


def test_a_written_file_loads_back_to_the_values_the_firmware_runs(tmp_path):
    """to_toml writes each decimal-unit field at the firmware's resolution: what `marcha search`
    and `marcha optimize` write is loadable (the loader refuses values finer than the C unit)."""
    ps = P.ParamSet(gait=P.make("gait", {"Lp": 53.1234567}), ga=P.default_params().ga)
    pf = paramfile.ParamFile("t", ps, paramfile.defaults_param_file().app)
    p = tmp_path / "w.toml"
    p.write_text(paramfile.to_toml(pf))
    assert load_param_file(p).params.gait.Lp == 53.123
