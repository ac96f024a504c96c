"""`marcha sensors`, `marcha calibrate soles` and the calibration fields `marcha upload` keeps, against
the real SITL firmware. The SITL's sensors come with the lockstep interface's simulated parts
(docs/physics.md); a SITL without them reports none wired, and the tests check what the commands
say then: the calibration runs in full once the SITL has its soles."""
from pathlib import Path

import pytest
from click.testing import CliRunner

from marcha.cli import main
from marcha.device.link import Client
from marcha.device.protocol import PROTOCOL
from marcha.device.sitl import Sitl, build

APP = PROTOCOL.param_groups.index("app")
NAMES = [a["name"] for a in PROTOCOL.app_params]


@pytest.fixture(scope="module")
def binary():
    return build()


@pytest.fixture
def sitl(binary, tmp_path):
    s = Sitl(binary=binary, eeprom=tmp_path / "eeprom.bin", speed=2.0).start()
    yield s
    s.stop()


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def _client(sitl) -> Client:
    """A client of its own on the SITL's port, closed after use (its reader thread would take the
    bytes of the commands run in between)."""
    return Client(sitl.port, timeout=sitl.timeout)


def _wired(sitl) -> int:
    c = _client(sitl)
    try:
        c.hello()
        return c.request("GET_SENSORS")[1]["sensors"]
    finally:
        c.close()


def _app(sitl, change=None) -> list[int]:
    """The device's app group (after setting `change`: name -> value), on a client of its own."""
    c = _client(sitl)
    try:
        c.hello()
        app = c.get_params(APP)
        if change:
            for k, v in change.items():
                app[NAMES.index(k)] = v
            c.set_params(APP, app)
        return c.get_params(APP)
    finally:
        c.close()


def test_sensors_command_reports_what_is_wired(sitl):
    wired = _wired(sitl)
    r = run("sensors", "--port", sitl.path)
    assert r.exit_code == 0, r.output
    assert ("IMU (MPU-6050): last read" in r.output) == bool(wired & 1)
    assert ("IMU: not wired to the firmware" in r.output) == (not wired & 1)
    assert ("soles (FSR 402): faults" in r.output) == bool(wired & 2)
    assert "estimate flags:" in r.output


def test_calibrate_soles(sitl, tmp_path):
    wired = _wired(sitl)
    out = tmp_path / "gains.toml"
    r = run("calibrate", "soles", "--port", sitl.path, "--write", out)
    if not wired & 2:
        assert r.exit_code == 1 and "the firmware has no soles wired" in r.output
        return
    assert r.exit_code == 0, r.output
    text = out.read_text()
    gains = [int(l.split("=")[1]) for l in text.splitlines() if l.startswith("sole_gain_")]
    assert len(gains) == 8 and all(700 <= g <= 1400 for g in gains), text
    app = _app(sitl)
    assert [app[NAMES.index(f"sole_gain_{k}")] for k in range(8)] == gains


def test_upload_keeps_the_devices_calibration_unless_the_file_sets_it(sitl, tmp_path):
    _app(sitl, {"sole_gain_3": 1100, "sole_gain_6": 870})
    r = run("upload", "--defaults", "--port", sitl.path)
    assert r.exit_code == 0, r.output
    assert "[app] 8 calibration values kept as the device has them" in r.output
    back = _app(sitl)
    assert back[NAMES.index("sole_gain_3")] == 1100 and back[NAMES.index("sole_gain_6")] == 870
    f = tmp_path / "p.toml"
    f.write_text("[app]\nsole_gain_3 = 950\n")
    r = run("upload", f, "--port", sitl.path)
    assert r.exit_code == 0, r.output
    assert "[app] 7 calibration values kept" in r.output
    back = _app(sitl)
    assert back[NAMES.index("sole_gain_3")] == 950 and back[NAMES.index("sole_gain_6")] == 870
    f.write_text("[app]\nsole_gain_3 = 5000\n")         # outside 250..4000: nothing sent
    r = run("upload", f, "--port", sitl.path)
    assert r.exit_code == 1 and "sole_gain_3" in r.output and "250..4000" in r.output
    assert _app(sitl)[NAMES.index("sole_gain_3")] == 950
