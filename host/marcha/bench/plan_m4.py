"""The firmware planner's on-chip time for a given parameter set (issue 17: a found gait's budget).

bench-m4's planner window case (``bench_plan_begin`` / ``bench_plan_slice``, test/bench_m4/bench_app.c)
runs on the default gait; with ``bench_plan_custom = 1`` and the gait and GA groups' C values in
``bench_plan_values`` (written into the emulated RAM before step 0) it configures the planner port
with them as SET_PARAMS would (the firmware's own validator) and runs that gait's windows instead.
The figures and verdicts are bench-m4's: every window's total and the longest slice by the flash
model, against 50 % of the step T and 2 ms.
"""
from __future__ import annotations

import io
import struct
from pathlib import Path

from marcha.bench.m4 import BUDGET_SLICE_S, BUDGET_WINDOW_SHARE, F_CPU_HZ, HarnessError, Target, planner_window


def configure(tgt: Target, pf) -> list[int]:
    """Write a ParamFile's gait and GA groups into the bench image's bench_plan_values and set
    bench_plan_custom; returns bench_plan_begin(0)'s out (rc, windows, instants, sample period us);
    raises HarnessError when the firmware refuses the parameters (rc -2)."""
    if not (tgt.has("bench_plan_values") and tgt.has("bench_plan_custom")):
        raise HarnessError(f"{tgt.elf_path}: no bench_plan_values (rebuild it: make build/bench_m4/bench.elf)")
    addr, size = tgt.symbols["bench_plan_values"]
    row = size // 2
    wire = pf.wire_values()
    for g, vals in enumerate((wire["gait"], wire["ga"])):
        if 4 * len(vals) > row:
            raise HarnessError(f"{len(vals)} values do not fit bench_plan_values' {row // 4} per group")
        tgt.uc.mem_write(addr + g * row, struct.pack(f"<{len(vals)}i", *vals))
    tgt.uc.mem_write(tgt.addr("bench_plan_custom"), struct.pack("<I", 1))
    begin = tgt.call("bench_plan_begin", 0).out
    if begin[0] != 0:
        raise HarnessError(f"the firmware's planner refused the parameters (bench_plan_begin returned {begin[0]})")
    return begin


def planner_figures(elf: Path, pf) -> dict:
    """The planner window figures (bench-m4's ``planner_window``) of a ParamFile's gait, plus the
    budget verdicts; raises HarnessError when the firmware refuses the parameters."""
    tgt = Target(elf)
    configure(tgt, pf)
    log = io.StringIO()
    w = planner_window(tgt, lambda *a: None, lambda *a: print(*a, file=log))
    w["log"] = log.getvalue()
    w["window_s"] = w["cycles"] / F_CPU_HZ
    w["budget_s"] = BUDGET_WINDOW_SHARE * w["step_s"]
    w["slice_s"] = w["slice_cycles"] / F_CPU_HZ
    w["window_ok"] = w["window_s"] <= w["budget_s"]
    w["slice_ok"] = w["slice_s"] <= BUDGET_SLICE_S
    return w
