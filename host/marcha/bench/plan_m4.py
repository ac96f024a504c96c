"""The firmware planner's on-chip time for a given parameter set (issue 17: a found gait's budget).

bench-m4's planner window case (``bench_plan_begin`` / ``bench_plan_slice``, test/bench_m4/bench_app.c)
runs on the default gait. Here the bench image is left as it is (its code layout, hence the flash
model's figures, stay bench-m4's): after ``bench_plan_begin(0)`` has set the planner port up, the
gait, GA and app groups' C values are written into the emulated RAM as a ``ps_record_t`` and the port's
own ``configure`` is called through its function pointer (the firmware's validation, as SET_PARAMS
does), then every window of that gait is begun through the port's ``begin`` and planned slice by
slice with ``bench_plan_slice``. The figures and verdicts are bench-m4's: each window's total and the
longest slice by the flash model, against 50 % of the step T and 2 ms.
"""
from __future__ import annotations

import struct
from pathlib import Path

from marcha.bench.m4 import BUDGET_SLICE_S, BUDGET_WINDOW_SHARE, F_CPU_HZ, HarnessError, Target, slice_kind

# app_planner_port_t (lib/app/include/app_ports.h), 32-bit pointers in declaration order
PORT_FIELDS = ("ctx", "validate", "group_count", "defaults", "configure", "steps", "instants", "instant_us",
               "begin", "slice")
PS_GROUPS, PS_MAX_VALUES = 3, 32      # lib/param_store: ps_record_t = uint8 count[3], int32 values[3][32]


def port(tgt: Target) -> dict[str, int]:
    raw = tgt.uc.mem_read(tgt.addr("bport"), 4 * len(PORT_FIELDS))
    return dict(zip(PORT_FIELDS, struct.unpack(f"<{len(PORT_FIELDS)}I", raw)))


def call_port(tgt: Target, name: str, *args):
    """Call one of the planner port's functions (bench_plan_begin(0) must have filled bport)."""
    from unicorn.arm_const import UC_ARM_REG_R0
    fn = port(tgt)[name]
    if not fn:
        raise HarnessError(f"planner port: {name} is not set (call bench_plan_begin(0) first)")
    run = tgt._run(f"port.{name}", fn & ~1, args)
    run.ret = struct.unpack("<i", struct.pack("<I", tgt.uc.reg_read(UC_ARM_REG_R0)))[0]
    return run


def configure(tgt: Target, pf) -> list[int]:
    """Configure the bench image's planner with a ParamFile's gait, GA and app groups (the app group's
    servo compliance and sag_ff: the sag feed-forward slices); returns what
    bench_plan_begin(0) gives for the default gait (0, windows, instants a window, sample period us);
    raises HarnessError when the firmware's validation refuses the parameters."""
    if tgt.call("bench_plan_begin", 0).out[0] != 0:
        raise HarnessError("bench_plan_begin(0) failed on the defaults")
    ctx = port(tgt)["ctx"]
    wire = pf.wire_values()
    rec = bytearray(4 + 4 * PS_GROUPS * PS_MAX_VALUES)
    for g, vals in enumerate((wire["gait"], wire["ga"], wire["app"])):   # HL_GROUP_GAIT, _GA, _APP
        if len(vals) > PS_MAX_VALUES:
            raise HarnessError(f"{len(vals)} values do not fit a ps_record_t group ({PS_MAX_VALUES})")
        rec[g] = len(vals)
        struct.pack_into(f"<{len(vals)}i", rec, 4 + 4 * PS_MAX_VALUES * g, *vals)
    scratch = tgt.addr("bwin")           # the planner's output window: unused until the first slice
    saved = bytes(tgt.uc.mem_read(scratch, len(rec)))
    tgt.uc.mem_write(scratch, bytes(rec))
    rc = call_port(tgt, "configure", ctx, scratch).ret
    tgt.uc.mem_write(scratch, saved)     # as it was: the slices report from that window
    if rc != 0:
        raise HarnessError(f"the firmware's planner refused the parameters (configure returned {rc})")
    return [0, call_port(tgt, "steps", ctx).ret & 0xFFFF, call_port(tgt, "instants", ctx).ret & 0xFFFF,
            call_port(tgt, "instant_us", ctx).ret & 0xFFFFFFFF]


def begin(tgt: Target, window: int) -> None:
    rc = call_port(tgt, "begin", port(tgt)["ctx"], window).ret
    if rc != 0:
        raise HarnessError(f"planner window {window}: begin returned {rc}")


def planner_figures(elf: Path, pf) -> dict:
    """Every planner window of a ParamFile's gait on the emulated Cortex-M4 (flash model): the worst
    window and the longest slice, and the budget verdicts."""
    tgt = Target(elf)
    _, windows, n, period_us = configure(tgt, pf)
    step_s = n * period_us * 1e-6
    per_window, worst_slice, k = [], None, 0
    for w in range(windows):
        begin(tgt, w)
        tot, slices = [0, 0.0], 0
        while True:
            r = tgt.call("bench_plan_slice", k)
            k += 1
            slices += 1
            tot[0] += r.instructions
            tot[1] += r.cycles
            if worst_slice is None or r.cycles > worst_slice[1]:
                worst_slice = (r.instructions, r.cycles, f"window {w}, slice {slices}: {slice_kind(r.out[2])}")
            if r.out[0] < 0:
                raise HarnessError(f"planner window {w}: slice {slices} failed")
            if r.out[0] >= n:
                break
            if slices >= 5000:
                raise HarnessError(f"planner window {w}: not complete after {slices} slices")
        per_window.append((tot, slices))
    worst = max(range(windows), key=lambda i: per_window[i][0][1])
    (wi, wc), ws = per_window[worst]
    out = {"n": windows, "instants": n, "worst": worst, "instr": wi, "cycles": wc, "slices": ws, "step_s": step_s,
           "slice_instr": worst_slice[0], "slice_cycles": worst_slice[1], "slice_kind": worst_slice[2]}
    out["window_s"] = wc / F_CPU_HZ
    out["budget_s"] = BUDGET_WINDOW_SHARE * step_s
    out["slice_s"] = worst_slice[1] / F_CPU_HZ
    out["window_ok"] = out["window_s"] <= out["budget_s"]
    out["slice_ok"] = out["slice_s"] <= BUDGET_SLICE_S
    return out
