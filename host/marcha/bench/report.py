"""The report of `make bench-m4`: time formats, the profile, the memory section and the budget
lines with their verdicts."""
from __future__ import annotations

from marcha.bench.harness import (CPI, CPI_PESSIMISTIC, F_CPU_HZ, FLASH_HZ, FLASH_SIZE, FMC_MISS_STALL,
                                  FMC_MISS_STALL_WORST, FMC_RATIO, FMC_SETS, FMC_WAYS, REFILL, Target)
from marcha.gait.playback import TICK_S
from marcha.bench.memory import (INDIRECT_TARGETS, largest_symbols, map_groups, section_sizes,
                                 stack_usage_files, static_stack_bounds)

BUDGET_FITNESS_INSTR = 3000
BUDGET_STEP_S = 0.5            # within 50 % of a 1 s step
BUDGET_WINDOW_SHARE = 0.5      # the firmware's planner window within 50 % of the default step
BUDGET_SLICE_S = 0.002         # one planner slice (issue 16: the servo tick and the link never wait)
BUDGET_ACCURACY_UM = 100       # 0.1 mm on sole points, CoM and ZMP
# a servo tick, its CPU (flash model) and its bus time (the servo bus; with the sensors their I2C
# burst and ADC reads) within the tick period less one planner slice: a slice still fits between ticks
BUDGET_TICK_S = TICK_S - BUDGET_SLICE_S


def fmt_n(n: int) -> str:
    return f"{n:,}"


def _t(seconds: float) -> str:
    return f"{seconds * 1e6:.1f} us" if seconds < 1e-3 else f"{seconds * 1e3:.2f} ms"


def fmt_t(instr: float, cycles: float = 0, pess: float = 0) -> str:
    """Time at CPI 1.25, under the flash model (cycles) and at the pessimistic end (pess)."""
    out = f"{_t(instr * CPI / F_CPU_HZ):>10}"
    if cycles:
        out += f" | flash model {_t(cycles / F_CPU_HZ)} (CPI {cycles / instr:.2f})"
    if pess:
        out += f" | pessimistic {_t(pess / F_CPU_HZ)} (CPI {pess / instr:.2f})"
    if not cycles and not pess:
        out += f" (CPI 1.5: {_t(instr * CPI_PESSIMISTIC / F_CPU_HZ)})"
    return out


def fmt_budget_s(instr: float, cycles: float, pess: float) -> str:
    """A time budget line's three figures, in seconds."""
    out = f"{instr * CPI / F_CPU_HZ:.3f} s at CPI {CPI}"
    if cycles:
        out += f", {cycles / F_CPU_HZ:.3f} s flash model (CPI {cycles / instr:.2f})"
    if pess:
        out += f", {pess / F_CPU_HZ:.3f} s pessimistic (CPI {pess / instr:.2f})"
    return out


def verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


# bench_plan_slice's kinds of planner slice (test/bench_m4/bench_app.c), by its out[2]
SLICE_KINDS = ("instant's first GA slice (gait sampling)", "later GA slice", "smoothing or CoM/ZMP slice",
               "hip correction slice", "sag feed-forward slice")


def slice_kind(k: int) -> str:
    """bench_plan_slice's kind k with its article ("an instant's first GA slice ...")."""
    return ("an " if SLICE_KINDS[k][0] in "aeiou" else "a ") + SLICE_KINDS[k]



def header(tgt: Target, elf, p) -> None:
    p(f"bench-m4: Cortex-M4 (Unicorn {__import__('unicorn').__version__}, thumb, M-class, CPU model "
      f"cortex-m4) running {elf}")
    p(f"  time = instructions x CPI {CPI} / {F_CPU_HZ / 1e6:.0f} MHz (CPI {CPI}: single-cycle ALU and "
      f"SMULL/UMULL, 2-cycle loads, 2-4 cycle taken branches, flash wait states hidden by the FMC cache; "
      f"CPI {CPI_PESSIMISTIC} also shown)")
    if tgt._cs is not None:
        p(f"  flash model (the budgets are judged on it): Cortex-M4 TRM timings per decoded instruction "
          f"(loads/stores 2, UDIV 12, a conditional branch's {REFILL}-cycle refill only when the trace takes it) "
          f"+ the MK20DX256 flash at {FLASH_HZ / 1e6:.0f} MHz behind the FMC: every instruction fetch and "
          f"flash data read through a {FMC_WAYS}-way x {FMC_SETS}-set cache of 64-bit lines (LRU) and a 64-bit "
          f"speculation buffer; a miss stalls {FMC_MISS_STALL:g} cycles (2..4), a buffer hit the rest of its "
          f"{FMC_RATIO}-cycle read")
        p(f"  pessimistic end: every block-closing branch taken, every flash read outside the cache stalls "
          f"{FMC_MISS_STALL_WORST} (the speculation buffer hides nothing)")


def profile(res, p, profile_top: int = 10) -> None:
    worst = res.profiled
    p("")
    p(f"  profile of the worst {res.profiled_label}, instructions by function:")
    for fn, n in worst.by_function.most_common(profile_top):
        p(f"    {fn:<32} {n:>8,}  {100.0 * n / worst.instructions:5.1f} %")


def memory(tgt: Target, res, elf, map_path, obj_dir, p) -> None:
    figures, worst = res.figures, res.profiled
    p("")
    sizes = section_sizes(elf)
    static_ram = sizes.get(".data", 0) + sizes.get(".bss", 0)
    flash = sizes.get(".text", 0) + sizes.get(".ARM.exidx", 0) + sizes.get(".data", 0)
    figures.update(flash=flash, static_ram=static_ram)
    p(f"  memory (bench image = lib/ + harness, newlib-nano): flash {flash:,} B of {FLASH_SIZE // 1024} KB, "
      f"static RAM {static_ram:,} B (.data {sizes.get('.data', 0):,} + .bss {sizes.get('.bss', 0):,})")
    if map_path and map_path.exists():
        groups = map_groups(map_path)
        figures["groups"] = groups
        for g, v in sorted(groups.items(), key=lambda kv: -kv[1]["flash"]):
            p(f"    {g:<32} flash {v['flash']:>7,} B   RAM {v['ram']:>6,} B")
        if any(g.startswith("firmware") for g in groups):
            figures["fw_ram"] = sum(v["ram"] for g, v in groups.items() if not g.startswith("harness"))
            figures["fw_flash"] = sum(v["flash"] for g, v in groups.items() if not g.startswith("harness"))
            p(f"    firmware's portable core (firmware/marcha_fw.c + lib/ + libgcc/newlib; run by the firmware walks): "
              f"flash {figures['fw_flash']:,} B, static RAM {figures['fw_ram']:,} B")
    p("    largest symbols (nm --size-sort):")
    for size, kind, name in largest_symbols(elf, 8):
        p(f"      {size:>7,} B  {kind}  {name}")
    p(f"  stack high-water (painted stack, emulator): " +
      ", ".join(f"{k} {v:,} B" for k, v in figures["stack"].items()))
    bounds = {}
    if obj_dir and any(obj_dir.rglob("*.ci")):
        entry_of = {"pose": "bench_pose", "fitness stand-in": "bench_fitness", "ga_fitness": "bench_ga_fitness",
                    "ga_fitness_ik": "bench_ga_fitness_ik", "ga_instant": "bench_ga_instant",
                    "ga_instant_ik": "bench_ga_instant_ik", "replan_step": "bench_replan_step",
                    "replan_step_ik": "bench_replan_step_ik", "fourier": "bench_fourier",
                     "hip_correction": "bench_hip_correction",
                     "servo_tick": "bench_servo_tick",
                     "sag_slice": "bench_sag_slice"}
        entries = [entry_of[k] for k in figures["stack"] if k in entry_of]
        fw_entries = ["fw_poll", "fw_init"] if tgt.has("fw_poll") else []
        bounds = static_stack_bounds(obj_dir, entries, any_indirect=fw_entries)
        for e in fw_entries:
            if e in bounds:
                n_fw, chain_fw, unk_fw = bounds.pop(e)
                figures.setdefault("fw_stack", 0)
                if n_fw > figures["fw_stack"]:
                    figures["fw_stack"], figures["fw_chain"] = n_fw, chain_fw
        worst_entry = max(bounds, key=lambda e: bounds[e][0])
        n, chain, unknown = bounds[worst_entry]
        p(f"  static worst-case stack (gcc -fcallgraph-info=su call-graph walk, indirect fitness call -> "
          f"{', '.join(INDIRECT_TARGETS)}): " + ", ".join(f"{e.removeprefix('bench_')} {b[0]:,} B"
                                                          for e, b in bounds.items()))
        p(f"    deepest: {' -> '.join(chain)} = {n:,} B" +
          (f" (+ {', '.join(unknown)}: libgcc/newlib helpers, no frame size, counted 0; the painted figure includes them)"
           if unknown else ""))
        figures["static_stack"] = max(b[0] for b in bounds.values())
        if "fw_stack" in figures:
            p(f"  firmware (fw_poll / fw_init, every function-pointer call resolved to any address-taken "
              f"function): {figures['fw_stack']:,} B static bound; deepest: {' -> '.join(figures['fw_chain'])}")
    if obj_dir:
        frames = stack_usage_files(obj_dir)
        hot = [fn for fn, _ in worst.by_function.most_common(8) if fn in frames]
        if hot:
            p("    gcc -fstack-usage frames of the fitness path: " +
              ", ".join(f"{fn} {frames[fn]} B" for fn in hot))


def native_check(res, nat, p) -> None:
    figures, n_pose, n_fit, ga = res.figures, res.n_pose, res.n_fit, res.ga
    p("")
    if nat:
        n_checked = 3 * n_pose + (n_fit if ga else 0) + figures.get("n_checked_extra", 0) + sum(
            1 for k in ("ga_instant", "ga_instant_ik", "replan_step", "replan_step_ik", "fourier", "servo_tick",
                      "hip_correction")
            if k in figures)
        figures["n_checked"] = n_checked
        if figures["mismatches"]:
            for case, idx, want, got in figures["mismatches"][:5]:
                p(f"  MISMATCH {case}[{idx}]: native {want} vs Cortex-M4 {got}")
            p(f"  native check: {len(figures['mismatches'])} of {n_checked} cases DIFFER: harness broken")
        else:
            p(f"  native check: {n_checked} cases, Cortex-M4 outputs identical to the native build's")
    else:
        p("  native check: skipped (no native binary given)")
