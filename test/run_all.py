#!/usr/bin/env python3
"""Run the built C suites and pytest, then print one closing line `N passed, N failed`.

Each C suite prints Unity's result lines and its `N Tests N Failures N Ignored` summary (the
real Unity and the offline fallback print the same); pytest reports through a JUnit XML file.
A suite that crashes or prints no summary counts as one failure. Used by `make test`.
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

UNITY_SUMMARY = re.compile(r"^(\d+) Tests (\d+) Failures (\d+) Ignored", re.M)


def run_c_suite(binary: str) -> tuple[int, int, int]:
    print(f"=== C suite {Path(binary).name} ===", flush=True)
    try:
        proc = subprocess.run([binary], capture_output=True, text=True, timeout=600)
        out = proc.stdout + proc.stderr
    except subprocess.TimeoutExpired as e:
        out, proc = (e.stdout or "") if isinstance(e.stdout, str) else "", None
        print(out + f"\n{binary}: timed out", flush=True)
        return 0, 1, 0
    print(out, end="" if out.endswith("\n") else "\n", flush=True)
    m = UNITY_SUMMARY.findall(out)
    if not m:
        print(f"{binary}: no Unity summary (exit code {proc.returncode}): counted as 1 failure")
        return 0, 1, 0
    tests, failures, ignored = map(int, m[-1])
    if proc.returncode != 0 and failures == 0:
        print(f"{binary}: exit code {proc.returncode} with no failure reported: counted as 1 failure")
        failures = 1
    return tests - failures - ignored, failures, ignored


def run_pytest(paths: list[str]) -> tuple[int, int, int]:
    with tempfile.TemporaryDirectory() as tmp:
        xml = Path(tmp) / "pytest.xml"
        print(f"=== pytest {' '.join(paths)} ===", flush=True)
        proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                               f"--junitxml={xml}", *paths])
        if not xml.exists():
            return 0, 1, 0
        root = ET.parse(xml).getroot()
        suites = [root] if root.tag == "testsuite" else list(root)
        tests = sum(int(s.get("tests", 0)) for s in suites)
        failed = sum(int(s.get("failures", 0)) + int(s.get("errors", 0)) for s in suites)
        skipped = sum(int(s.get("skipped", 0)) for s in suites)
        if proc.returncode not in (0, 1) and failed == 0:
            failed = 1   # collection error, internal error or no test run
        return tests - failed - skipped, failed, skipped


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--c-suites", nargs="*", default=[])
    ap.add_argument("--pytest", nargs="*", default=[])
    args = ap.parse_args()
    passed = failed = skipped = 0
    for b in args.c_suites:
        p, f, s = run_c_suite(b)
        passed, failed, skipped = passed + p, failed + f, skipped + s
    if args.pytest:
        p, f, s = run_pytest(args.pytest)
        passed, failed, skipped = passed + p, failed + f, skipped + s
    if passed + failed == 0:
        failed = 1
        print("no test ran")
    tail = f", {skipped} skipped" if skipped else ""
    print(f"{passed} passed, {failed} failed{tail}")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
