"""The budget lines of `make bench-m4`: each a figure, its budget and a verdict, collected in
figures["verdicts"] as (line, shipped, ok); a FAIL of a shipped configuration makes `make bench-m4`
exit non-zero (m4.main). A variant the firmware accepts but does not ship as a default is labelled
"not shipped" and does not set the exit status.

The RAM line is the whole image as the chip holds it: every static of the Teensy firmware (from the
real link's ELF when PlatformIO has built one, else the bench link's portable core, the Arduino glue's
two statics by their sizes and the Teensy core's and newlib's shares of the real link as stated
constants), the firmware's measured worst stack path (painted, over fw_init and every fw_poll of the
firmware walks) and the interrupt frames that can stack on it, against 75 % of the 64 KB."""
from __future__ import annotations

from pathlib import Path

from marcha.bench.fw_m4 import MODEL_NAMES, MODELS
from marcha.bench.harness import F_CPU_HZ, RAM_BASE, RAM_SIZE
from marcha.bench.report import (BUDGET_ACCURACY_UM, BUDGET_FITNESS_INSTR, BUDGET_SLICE_S, BUDGET_STEP_S,
                                 BUDGET_TICK_S, BUDGET_WINDOW_SHARE, fmt_budget_s, fmt_t, verdict)

# The whole image's RAM: within 75 % of the MK20DX256's 64 KB (the closed loop's line: a 16 KB reserve
# for what the measurement cannot see, the host link's and the sensors' buffers still to come)
BUDGET_IMAGE_RAM_SHARE = 0.75
# The real `pio run -e teensy31` link (platform teensy 5.2.0, Teensy core 1.62): the Teensy core's own
# statics (USB buffers and descriptors, Serial1's buffers, the systick count) and newlib's (the C
# library the core links: its reentrancy data and the malloc state) in static RAM
TEENSY_CORE_RAM = 2112
TEENSY_NEWLIB_RAM = 1072
# The Teensyduino Wire library the sensors' I2C port links (lib/sensors_teensy; not in that link): its
# objects `Wire` and `Wire1` (188 B each: WireKinetis.cpp compiled for the MK20DX256 with
# arm-none-eabi-gcc -O2; Wire1 stays, its i2c1_isr being in the vector table) and its ISR's one static byte
TEENSY_WIRE_RAM = 2 * 188 + 1
PIO_ELF = Path(".pio/build/teensy31/firmware.elf")
# Interrupt frames that can stack on the deepest path: the core's USB, Serial1 (UART0 status) and
# SysTick handlers at three priority levels, each nesting on the one below: 8 registers pushed by the
# exception entry (32 B; the MK20DX256 has no FPU context) plus 4 B of alignment, and the handler's
# own frame, not compiled here (the Teensy core): taken as 96 B each
IRQ_LEVELS, IRQ_HW_FRAME, IRQ_HANDLER_FRAME = 3, 36, 96
# the core's ResetHandler -> main() -> loop() frames above fw_poll (not compiled here): taken as 32 B
CORE_CALL_FRAMES = 32


def pio_image_ram(elf: Path) -> int:
    """Static RAM of a linked image: its allocated sections inside the chip's RAM (.data, .bss, the
    Teensy core's USB buffer sections), from the ELF section table."""
    from elftools.elf.elffile import ELFFile

    total = 0
    with open(elf, "rb") as fh:
        for sec in ELFFile(fh).iter_sections():
            if sec["sh_flags"] & 0x2 and RAM_BASE <= sec["sh_addr"] < RAM_BASE + RAM_SIZE:   # SHF_ALLOC
                total += sec["sh_size"]
    return total


def image_ram(figures: dict, glue: tuple[int, int], pio_elf: Path | None = None) -> dict:
    """The RAM line's parts (bytes) and where each comes from."""
    stack = max((w["stack"] for w in figures.get("walks", {}).values()), default=0)
    irq = IRQ_LEVELS * (IRQ_HW_FRAME + IRQ_HANDLER_FRAME)
    out = {"stack": stack + CORE_CALL_FRAMES, "stack_painted": stack, "irq": irq,
           "stack_bound": figures.get("fw_stack", 0)}
    if pio_elf is not None and pio_elf.exists():
        out.update(statics=pio_image_ram(pio_elf), source=f"the PlatformIO link ({pio_elf})")
    else:
        groups = figures["groups"]
        portable = sum(v["ram"] for g, v in groups.items() if not g.startswith(("harness", "newlib", "libgcc")))
        out.update(portable=portable, glue=sum(glue), core=TEENSY_CORE_RAM, newlib=TEENSY_NEWLIB_RAM,
                   wire=TEENSY_WIRE_RAM, gait_memo=groups.get("lib/gait", {}).get("ram", 0),
                   statics=portable + sum(glue) + TEENSY_CORE_RAM + TEENSY_NEWLIB_RAM + TEENSY_WIRE_RAM,
                   source="the bench link (portable core) + the Teensy core's and newlib's shares of the real link")
    out["total"] = out["statics"] + out["stack"] + out["irq"]
    out["budget"] = int(BUDGET_IMAGE_RAM_SHARE * RAM_SIZE)
    return out


def _line(figures, p, text: str, ok: bool, shipped: bool = True, note: str = "") -> None:
    v = verdict(ok) if shipped or ok else "FAIL (not shipped: no effect on the exit status)"
    ok = bool(ok)
    figures.setdefault("verdicts", []).append((text.split(":")[0].strip(), shipped, ok))
    p(f"    {text}  {v}{note}")


def _at_models(w: dict, limit_s: float) -> str:
    return ", ".join(f"{MODEL_NAMES[m]} {w['s'][m] * 1e3 if limit_s < 0.1 else w['s'][m]:.{2 if limit_s < 0.1 else 3}f}"
                     f"{' ms' if limit_s < 0.1 else ' s'} (margin {100 * (1 - w['s'][m] / limit_s):+.0f} %)"
                     for m in MODELS)


def walk_lines(figures: dict, p, walks: dict) -> None:
    """The budget lines of the firmware walks on the chip (marcha.bench.fw_m4): each walk's worst
    window, worst slice, late ticks and plans, and its servo tick."""
    for name, w in walks.items():
        limit = BUDGET_WINDOW_SHARE * w["step_s"]
        ww = w["windows"][w["worst"]]
        _line(figures, p, f"firmware planner window, {w['label']} (worst of {len(w['windows'])}: window {w['worst']}, "
              f"{ww['slices']} slices, {ww['instr']:,} instructions) <= {limit:.2f} s (50 % of the {w['step_s']:.2f} s "
              f"step): {_at_models(ww, limit)}", ww["s"]["flash"] <= limit)
    for name, w in walks.items():
        s = w["worst_slice"]
        _line(figures, p, f"planner slice, {w['label']} <= {BUDGET_SLICE_S * 1e3:.0f} ms: worst {s['instr']:,} instr "
              f"({s['at']}): {_at_models(s, BUDGET_SLICE_S)}", s["s"]["flash"] <= BUDGET_SLICE_S)
    for name, w in walks.items():
        t = w["worst_tick"]
        seen = w["seen"]
        ok = seen["tick_late"] == 0 and seen["plan_late"] == 0 and seen["late_logs"] == 0
        _line(figures, p, f"the walk on the chip, {w['label']}: no tick more than a tick late, no plan late: "
              f"{seen['tick_late']} TICK_LATE, {seen['plan_late']} PLAN_LATE, {seen['late_logs']} of {seen['logs']} LOG "
              f"records late, {seen['degraded_logs']} degraded; ticks at most {w['tick_late_max_us']} us behind; the "
              f"servo tick {t['instr']:,} instr, {t['s']['flash'] * 1e3:.2f} ms on the flash model "
              f"({t['s']['pess'] * 1e3:.2f} ms pessimistic)", ok)
    for name, w in walks.items():
        t = w["worst_tick"]
        _line(figures, p, f"servo tick, {w['label']}: CPU (flash model) + bus time <= {BUDGET_TICK_S * 1e3:.0f} ms "
              f"(the tick less a planner slice): worst {w['tick_total_ms']:.2f} ms ({w['tick_total_bus_us']} us on the "
              f"buses; margin {100 * (1 - w['tick_total_ms'] * 1e-3 / BUDGET_TICK_S):+.0f} %); the tick's CPU at most "
              f"{t['instr']:,} instr: {t['s']['cpi1.25'] * 1e3:.2f} ms at CPI 1.25, {t['s']['flash'] * 1e3:.2f} ms flash "
              f"model, {t['s']['pess'] * 1e3:.2f} ms pessimistic", w["tick_total_ms"] * 1e-3 <= BUDGET_TICK_S)


def budgets(res, p, glue: tuple[int, int], pio_elf: Path | None = PIO_ELF) -> None:
    figures, acc, source = res.figures, res.acc, res.source
    p("")
    p("  budget lines (time budgets judged on the flash model; the margins at every price):")
    from marcha.gait.params import GaParams
    dga = GaParams()
    fit = [("joint-gene GA", "fitness", True),
           (f"analytic-IK GA, rate limit off, worst of level legs {figures['fitness_ik_level']:,} and clamped legs "
            f"{figures['fitness_ik_clamped']:,}", "fitness_ik", True),
           (f"the default configuration: IK, the CoM-tracking fitness ([ga] fitness = {dga.fitness}, w_acc {dga.w_acc:g}), "
            f"joint-rate limit on with a previous instant, {figures['n_default']} inputs, {figures['n_default_tilted']} "
            f"with a tilted sole, {figures['n_default_clamped']} with a leg at a joint limit", "fitness_default", True),
           (f"the CoM-tracking fitness with w_acc 5, not shipped (the defaults: w_acc {dga.w_acc:g}), the default "
            f"configuration's {figures['n_default']} inputs", "fitness_com", False)]
    for mode, key, shipped in fit:
        n = figures[key]
        _line(figures, p, f"fitness evaluation ({mode}) <= {BUDGET_FITNESS_INSTR:,} instructions: worst {n:,} "
              f"({fmt_t(n, figures[key + '_cycles'], figures[key + '_pess']).strip()})", n <= BUDGET_FITNESS_INSTR, shipped)
    for key, mode in (("replan_step", "joint-gene GA"), ("replan_step_ik", "analytic-IK GA")):
        _line(figures, p, f"replan one step ({mode}; 50 instants, pop 12, 12 gen, gate and early stop off) <= "
              f"{BUDGET_STEP_S:.2f} s: {figures[key]:,} instr = "
              f"{fmt_budget_s(figures[key], figures[key + '_cycles'], figures[key + '_pess'])}",
              figures[key + "_cycles"] / F_CPU_HZ <= BUDGET_STEP_S)
    walk_lines(figures, p, figures.get("walks", {}))
    ram = image_ram(figures, glue, pio_elf)
    figures["image_ram"] = ram
    parts = (f"statics {ram['statics']:,} (portable core {ram['portable']:,} incl. lib/gait's cart-table memo "
             f"{ram['gait_memo']:,}, the Arduino glue {ram['glue']:,}, the Teensy core {ram['core']:,}, its Wire "
             f"library {ram['wire']:,}, newlib {ram['newlib']:,})" if "portable" in ram
             else f"statics {ram['statics']:,} ({ram['source']})")
    _line(figures, p, f"whole image RAM <= {BUDGET_IMAGE_RAM_SHARE:.0%} of {RAM_SIZE // 1024} KB ({ram['budget']:,} B): "
          f"{parts} + stack {ram['stack']:,} (painted worst path {ram['stack_painted']:,} + the core's main/loop "
          f"{CORE_CALL_FRAMES}) + interrupt frames {ram['irq']:,} = {ram['total']:,} B "
          f"({100 * ram['total'] / RAM_SIZE:.0f} % of 64 KB; the static call-graph bound of the stack, "
          f"{ram['stack_bound']:,} B, would give {ram['total'] - ram['stack'] + ram['stack_bound']:,} B)",
          ram["total"] <= ram["budget"])
    worst_acc = max(acc.values())
    _line(figures, p, f"accuracy <= {BUDGET_ACCURACY_UM} um on soles, CoM, ZMP over {source}: {worst_acc:.1f} um",
          worst_acc <= BUDGET_ACCURACY_UM)
    bad = [t for t, shipped, ok in figures["verdicts"] if shipped and not ok]
    figures["shipped_fail"] = bad
    p("")
    p(f"  {'every budget line of a shipped configuration holds' if not bad else 'FAIL of a shipped configuration: ' + '; '.join(bad)}")


def doc_figures(figures: dict) -> dict:
    """Flat figures for the docs' regions (marcha.codegen.docs reads them from figures.json)."""
    v: dict = {}
    for key, p in (("defaults", "d"), ("full_search", "f"), ("closed_loop", "c")):
        w = figures.get("walks", {}).get(key)
        if not w:
            continue
        ww = w["windows"][w["worst"]]
        v[f"{p}_win_n"], v[f"{p}_win_worst"], v[f"{p}_win_instr"] = len(w["windows"]), w["worst"], ww["instr"]
        limit = BUDGET_WINDOW_SHARE * w["step_s"]
        for m, k in (("cpi1", "cpi1"), ("cpi1.25", "cpi125"), ("flash", "flash"), ("pess", "pess")):
            v[f"{p}_win_{k}_s"] = ww["s"][m]
            v[f"{p}_win_{k}_margin"] = 100 * (1 - ww["s"][m] / limit)
            v[f"{p}_slice_{k}_ms"] = w["worst_slice"]["s"][m] * 1e3
            v[f"{p}_slice_{k}_margin"] = 100 * (1 - w["worst_slice"]["s"][m] / BUDGET_SLICE_S)
        v[f"{p}_slice_at"] = w["worst_slice"]["at"]
        v[f"{p}_slice_instr"] = w["worst_slice"]["instr"]
        v[f"{p}_tick_instr"] = w["worst_tick"]["instr"]
        v[f"{p}_tick_flash_ms"] = w["worst_tick"]["s"]["flash"] * 1e3
        v[f"{p}_tick_pess_ms"] = w["worst_tick"]["s"]["pess"] * 1e3
        v[f"{p}_tick_median_ms"] = w["tick_median_cycles"] / F_CPU_HZ * 1e3
        v[f"{p}_tick_cpi125_ms"] = w["worst_tick"]["s"]["cpi1.25"] * 1e3
        v[f"{p}_tick_total_ms"] = w["tick_total_ms"]
        v[f"{p}_tick_bus_us"] = w["tick_total_bus_us"]
        v[f"{p}_tick_ok"] = verdict(w["tick_total_ms"] * 1e-3 <= BUDGET_TICK_S)
        v[f"{p}_walk_ticks"], v[f"{p}_balance_ticks"] = w["walk_ticks"], w["balance_ticks"]
        v[f"{p}_estimate_ticks"], v[f"{p}_commands"] = w["estimate_ticks"], w["commands"]
        v[f"{p}_closed_instr"] = w["closed_tick"]["instr"]
        v[f"{p}_closed_flash_ms"] = w["closed_tick"]["s"]["flash"] * 1e3
        v[f"{p}_closed_cpi125_ms"] = w["closed_tick"]["s"]["cpi1.25"] * 1e3
        for s in ("logs", "optimized_logs", "late_logs", "degraded_logs", "tick_late", "plan_late"):
            v[f"{p}_{s}"] = w["seen"][s]
        v[f"{p}_behind_us"] = w["tick_late_max_us"]
        v[f"{p}_cmd_flash_ms"] = w["worst_command"]["s"]["flash"] * 1e3
        v[f"{p}_cmd_at"] = w["worst_command"]["at"]
        v[f"{p}_stack"] = w["stack"]
        v[f"{p}_steps"] = w["steps"]
        v[f"{p}_win_ok"] = verdict(ww["s"]["flash"] <= limit)
        v[f"{p}_slice_ok"] = verdict(w["worst_slice"]["s"]["flash"] <= BUDGET_SLICE_S)
        v[f"{p}_late_ok"] = verdict(w["seen"]["tick_late"] == 0 and w["seen"]["plan_late"] == 0
                                    and w["seen"]["late_logs"] == 0)
    d, c = figures.get("walks", {}).get("defaults"), figures.get("walks", {}).get("closed_loop")
    if d and c:   # what the closed loop adds to the servo tick: its code, the divisions and the model's pose it calls
        v["c_tick_growth_instr"] = c["worst_tick"]["instr"] - d["worst_tick"]["instr"]
        v["c_tick_growth_flash_ms"] = (c["worst_tick"]["s"]["flash"] - d["worst_tick"]["s"]["flash"]) * 1e3
        v["c_tick_growth_median_ms"] = (c["tick_median_cycles"] - d["tick_median_cycles"]) / F_CPU_HZ * 1e3
    ram = figures.get("image_ram")
    if ram:
        for k in ("statics", "portable", "glue", "core", "wire", "newlib", "gait_memo", "stack", "stack_painted", "irq",
                  "total", "budget", "stack_bound"):
            if k in ram:
                v[f"ram_{k}"] = ram[k]
        v["ram_pct"] = 100 * ram["total"] / RAM_SIZE
        v["ram_bound_total"] = ram["total"] - ram["stack"] + ram["stack_bound"]
        v["ram_ok"] = verdict(ram["total"] <= ram["budget"])
        v["ram_core_frames"], v["ram_irq_levels"] = CORE_CALL_FRAMES, IRQ_LEVELS
    v["shipped_ok"] = "every line of a shipped configuration holds" if not figures.get("shipped_fail") else \
        "FAIL: " + "; ".join(figures["shipped_fail"])
    return v
