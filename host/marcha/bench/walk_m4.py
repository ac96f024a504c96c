"""`make bench-walk`: the commanded walk on the emulated Cortex-M4 (marcha.bench.fw_m4's firmware
walk with WALK commands: one changing at every step, and one the same at every step) and its budget
lines, judged as bench-m4 judges the firmware walks (marcha.bench.budgets.walk_lines). Exit 1 when a
line fails, 2 when the harness is broken. Kept apart from `make bench-m4` while the commanded walk
misses its lines (docs/performance.md, "Not measured / not done")."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from marcha.bench import budgets, fw_m4
from marcha.bench.harness import HarnessError, Target


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m marcha.bench.walk_m4", description=__doc__)
    ap.add_argument("--elf", type=Path, required=True)
    ap.add_argument("--map", type=Path, required=True)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    p = print
    try:
        walks = fw_m4.run_walks(Target(a.elf), a.map, p, fw_m4.COMMANDED)
    except HarnessError as e:
        print(f"bench-walk: harness error: {e}", file=sys.stderr)
        return 2
    figures: dict = {"walks": walks}
    p("")
    p("  budget lines of the commanded walks (time budgets judged on the flash model):")
    budgets.walk_lines(figures, p, walks)
    if a.json:
        a.json.write_text(json.dumps(figures, indent=1), encoding="utf-8")
    bad = [t for t, _shipped, ok in figures["verdicts"] if not ok]
    p("")
    p("  every line holds" if not bad else "  FAIL: " + "; ".join(bad))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
