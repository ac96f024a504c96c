"""The offline Unity fallback (test/unity_fallback/) prints exactly what the real Unity prints.

A tiny suite with one passing, one failing and one ignored test is built with the fallback (the
Makefile's native warning flags, -Werror) and run. The expected transcript below is the real
ThrowTheSwitch Unity's output for the same source, byte for byte (checked by hand against the
Unity version named in docs/testing.md), so the fallback's format cannot drift from it, and
test/run_all.py must count it as 1 passed, 1 failed, 1 ignored.
"""
from __future__ import annotations

import importlib.util
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
FALLBACK = ROOT / "test" / "unity_fallback"

SUITE = """\
#include "unity.h"

void setUp(void) {}
void tearDown(void) {}

static void test_passes(void) { TEST_ASSERT_EQUAL_INT32(42, 40 + 2); }
static void test_fails(void) { TEST_ASSERT_EQUAL_INT32_MESSAGE(5, 2 + 2, "sum"); }
static void test_ignored(void) { TEST_IGNORE_MESSAGE("not yet"); }

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_passes);
    RUN_TEST(test_fails);
    RUN_TEST(test_ignored);
    return UNITY_END();
}
"""

# the real Unity's stdout for SUITE (PASS carries the RUN_TEST line, FAIL/IGNORE the assert's line)
REAL_UNITY_OUTPUT = (
    "probe_suite.c:13:test_passes:PASS\n"
    "probe_suite.c:7:test_fails:FAIL: Expected 5 Was 4. sum\n"
    "probe_suite.c:8:test_ignored:IGNORE: not yet\n"
    "\n"
    "-----------------------\n"
    "3 Tests 1 Failures 1 Ignored \n"
    "FAIL\n"
)

CFLAGS = ["-std=c11", "-O2", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion", "-Wshadow"]


def _load_run_all():
    spec = importlib.util.spec_from_file_location("run_all", ROOT / "test" / "run_all.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def suite_binary(tmp_path_factory) -> Path:
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc, "no C compiler: `make setup` installs gcc"
    work = tmp_path_factory.mktemp("unity_fallback")
    (work / "probe_suite.c").write_text(SUITE)
    exe = work / "probe_suite"
    # compile from inside `work` with a relative source name so __FILE__ is "probe_suite.c"
    subprocess.run([cc, *CFLAGS, f"-I{FALLBACK}", "-o", str(exe), "probe_suite.c",
                    str(FALLBACK / "unity.c")], cwd=work, check=True, capture_output=True, text=True)
    return exe


def test_fallback_prints_real_unity_lines_and_summary(suite_binary):
    proc = subprocess.run([str(suite_binary)], capture_output=True, text=True, timeout=30)
    assert proc.stdout == REAL_UNITY_OUTPUT
    assert proc.stderr == ""
    assert proc.returncode == 1  # UNITY_END() returns the number of failures


def test_run_all_counts_the_summary(suite_binary, capsys):
    run_all = _load_run_all()
    assert run_all.run_c_suite(str(suite_binary)) == (1, 1, 1)  # passed, failed, ignored
    assert "3 Tests 1 Failures 1 Ignored" in capsys.readouterr().out


def test_run_all_parses_the_summary_text():
    run_all = _load_run_all()
    found = run_all.UNITY_SUMMARY.findall(REAL_UNITY_OUTPUT)
    assert found == [("3", "1", "1")]
    # Windows line ends (UNITY_PRINT_EOL can be "\r\n") parse the same
    assert run_all.UNITY_SUMMARY.findall(REAL_UNITY_OUTPUT.replace("\n", "\r\n")) == [("3", "1", "1")]
