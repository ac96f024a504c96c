"""The firmware itself on the emulated Cortex-M4: a walk as the chip runs it (test/bench_m4/bench_fw.c).

firmware/marcha_fw.c's ``fw_init`` and then ``fw_poll`` over and over, as the Teensy's ``loop()``
calls it, on a bench board with lib/dxl_sim's simulated AX-18A set on the bus port. The host side
(HELLO, TORQUE on, PLAN, START, a GET_STATUS keep-alive every 200 ms) is queued into the board's USB
input. The clock the firmware reads is the simulated bus time plus the CPU time of the poll in
progress, that time the flash model's cycles of the firmware's own code (the simulated servos' and
the bench board's functions left out) counted as they run, so lib/app schedules its plan slices,
measures them and meets or misses its ticks as on the chip under the flash model. Each poll is
counted; a poll that ran the servo tick is a tick, one that ran ``app_plan_slice`` a slice of the
window of the step being planned. Per window: the work of its slices under every price (CPI 1.0,
1.25, the flash model, the pessimistic end); per walk: the worst tick and slice, the painted stack
of every poll, late ticks and plans, the LOG records' flags.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from marcha.bench.harness import F_CPU_HZ, HarnessError, Run, Target
from marcha.bench.memory import functions_in
from marcha.device.logs import EST_ATTITUDE, EST_COM

KEEPALIVE_US = 200_000          # the host's GET_STATUS period (link_timeout_ms 1000 by default)
MAX_POLLS = 400_000
CMD_HELLO, CMD_TORQUE, CMD_PLAN, CMD_START, CMD_STATUS, CMD_SET_GA, CMD_SET_GAIT, CMD_GATE_OFF, CMD_SET_APP = range(9)
STATE_IDLE, STATE_PLANNING, STATE_READY, STATE_WALKING = 0, 1, 2, 3
STATE_NAMES = {0: "IDLE", 1: "PLANNING", 2: "READY", 3: "WALKING"}
EST_ATTITUDE_COM = EST_ATTITUDE | EST_COM   # the estimate the balance layer acts on
# the closed loop's own code at the servo tick (objects of the link map): the sensors' drivers, the
# estimator, lib/app's sensing, balance and fall detection, lib/balance's law and the leg IK they call
# (the servo tick calls ga_ik for nothing else); the model's pose that the balance layer and the sag
# feedback both use is counted with the rest of the tick
CLOSED_LOOP_CODE = ("lib/mpu6050/", "lib/soles/", "lib/estimator/", "lib/balance/", "app_sense.o", "app_balance.o",
                    "app_fall.o", "ga_ik.o")
# bench_fw_seen_out's order (bench_fw.c, bench_fw_seen)
SEEN = ("logs", "flags_or", "late_logs", "optimized_logs", "degraded_logs", "tick_late", "plan_late", "walk_done",
        "max_log_cycles", "nacks", "bytes")


@dataclass
class Work:
    """Instructions and cycles of the firmware's own code (flash model, pessimistic end)."""
    instr: int = 0
    cycles: float = 0.0
    pess: float = 0.0

    def add(self, w: "Work") -> None:
        self.instr += w.instr
        self.cycles += w.cycles
        self.pess += w.pess

    def seconds(self, model: str) -> float:
        """The time under a price: "cpi1", "cpi1.25", "flash", "pess"."""
        if model == "flash":
            return self.cycles / F_CPU_HZ
        if model == "pess":
            return self.pess / F_CPU_HZ
        return self.instr * float(model.removeprefix("cpi")) / F_CPU_HZ


MODELS = ("cpi1", "cpi1.25", "flash", "pess")
MODEL_NAMES = {"cpi1": "CPI 1.0", "cpi1.25": "CPI 1.25", "flash": "flash model", "pess": "pessimistic end"}


@dataclass
class Walk:
    label: str
    windows: dict = field(default_factory=dict)     # plan step -> Work of its slices
    slices: dict = field(default_factory=dict)      # plan step -> slice count
    worst_slice: Work = field(default_factory=Work)
    worst_slice_at: str = ""
    worst_tick: Work = field(default_factory=Work)
    worst_command: Work = field(default_factory=Work)
    worst_tick_profile: list = field(default_factory=list)
    tick_cycles: list = field(default_factory=list)
    worst_command_at: str = ""
    ticks: int = 0
    commands: int = 0                               # WALK commands sent while walking (the stop included)
    walk_ticks: int = 0                             # ticks while WALKING
    balance_ticks: int = 0                          # ... of them, ticks the balance layer moved the goals in
    estimate_ticks: int = 0                         # ... ticks with the estimate's attitude and CoM valid
    worst_closed: Work = field(default_factory=Work)   # the closed loop's own code in a tick, its worst
    worst_tick_total_s: float = 0.0                 # a tick's CPU (flash model) + its bus time, the worst
    worst_tick_total_bus_us: int = 0
    stack: int = 0                                  # deepest painted stack of fw_init and every poll
    stack_at: str = ""
    seen: dict = field(default_factory=dict)
    tick_late_max_us: int = 0
    plans_late: int = 0
    steps: int = 0
    n_inst: int = 0
    inst_us: int = 0
    sim_s: float = 0.0


def slice_kind(r: Run) -> str:
    """What a plan slice did, from the functions it ran."""
    fns = r.by_function
    if any(f.startswith("sag_ff") for f in fns):
        return "a sag feed-forward slice"
    if any("correct" in f for f in fns):
        return "a hip correction slice"
    if "ga_run_step" in fns:
        return "a GA slice" + (" (with the instant's gait sampling)" if "gait_sample_at" in fns else "")
    if any("smooth" in f for f in fns):
        return "a smoothing slice"
    return "a CoM/ZMP slice"


def _firmware_work(r: Run, exclude: set[str]) -> Work:
    ex = [f for f in r.by_function if f in exclude or f.startswith(("bench_", "out_"))]
    return Work(r.instructions - sum(r.by_function[f] for f in ex),
                r.cycles - sum(r.cycles_by_function[f] for f in ex),
                r.pess - sum(r.pess_by_function[f] for f in ex))


def walk(tgt: Target, map_path: Path, label: str = "defaults", ga: tuple[tuple[int, int], ...] = (),
         gait: tuple[tuple[int, int], ...] = (), gate_off: bool = False, app: tuple[tuple[int, int], ...] = (),
         sensors: bool = False, commands: tuple[tuple[int, int, int], ...] = ()) -> Walk:
    """Boot the firmware, plan and walk the default gait (with the [ga], [gait] and [app] fields in ga,
    gait, app set by SET_PARAMS first, as (field index, C value); gate_off: the stability gate off once
    PLAN has configured the planner; sensors: the board's IMU and soles wired to lib/sensor_sim;
    commands: a commanded walk, (forward mm, lateral mm, turn cdeg) a step: the first sent before PLAN,
    each next one as the step before it starts playing, a WALK stop after the last), poll by poll until
    WALK_DONE."""
    if not tgt.has("bench_fw_poll"):
        raise HarnessError("the bench image has no bench_fw_poll (test/bench_m4/bench_fw.c)")
    # the plant's code (the simulated servos, the sensors' register file and ADC) is not the firmware's
    exclude = (functions_in(map_path, "lib/dxl_sim/") | functions_in(map_path, "lib/sensor_sim/")
               | {"bench_fw_micros", "bench_fw_cycles"})
    tgt.start_clock("bench_fw_cpu_cycles", ("bench_fw_cycles",), exclude)
    closed = set().union(*(functions_in(map_path, part) for part in CLOSED_LOOP_CODE))
    w = Walk(label)
    tgt.call("bench_fw_boot", 1 if sensors else 0, counted=False)
    r = tgt.call("bench_fw_init", 0)
    w.stack, w.stack_at = r.stack_bytes, "fw_init"
    queue = ([CMD_HELLO, CMD_TORQUE] + [CMD_SET_GA | (f << 24) | ((v & 0xFFFF) << 8) for f, v in ga]
             + [CMD_SET_GAIT | (f << 24) | ((v & 0xFFFF) << 8) for f, v in gait]
             + [CMD_SET_APP | (f << 24) | ((v & 0xFFFF) << 8) for f, v in app])
    for c in queue:
        tgt.call("bench_fw_send", c, counted=False)
    if commands:
        tgt.call("bench_fw_walk", *(v & 0xFFFFFFFF for v in commands[0]), 0, counted=False)
    tgt.call("bench_fw_send", CMD_PLAN, counted=False)
    last_step = -1
    started = gate_done = False
    sim_us = 0
    next_keepalive = KEEPALIVE_US
    plan_step = 0
    for n in range(MAX_POLLS):
        r = tgt.call("bench_fw_poll", n)
        (state, ticks, _step, pstep, _done, _active, ready, wait_us, late_max, plans_late, steps, n_inst, rx, inst_us,
         bal_active, est_flags, imu_calibrated, bus_us) = r.out
        work = _firmware_work(r, exclude)
        if r.stack_bytes > w.stack:
            w.stack, w.stack_at = r.stack_bytes, f"poll {n}"
        kind = ("tick" if r.by_function.get("app_servo_tick") else
                "slice" if r.by_function.get("app_plan_slice") else "idle")
        if rx and work.cycles > w.worst_command.cycles:   # a host command handled in the same poll
            w.worst_command = work
            w.worst_command_at = (f"poll {n}, {STATE_NAMES.get(state, state)}: {rx} host bytes and "
                                  f"{'the servo tick' if kind == 'tick' else 'a plan slice' if kind == 'slice' else 'no tick or slice'}")
        if rx and kind in ("slice", "tick"):   # a poll that also handled a host command is reported apart
            kind += "+command"
        if kind.startswith("tick"):
            w.ticks += 1
        if kind.startswith("tick") and state == STATE_WALKING:
            w.walk_ticks += 1
            w.balance_ticks += bal_active
            w.estimate_ticks += (est_flags & EST_ATTITUDE_COM) == EST_ATTITUDE_COM
        if kind == "tick":
            own = Work(sum(r.by_function.get(f, 0) for f in closed), sum(r.cycles_by_function.get(f, 0) for f in closed),
                       sum(r.pess_by_function.get(f, 0) for f in closed))
            if own.cycles > w.worst_closed.cycles:
                w.worst_closed = own
            if work.seconds("flash") + bus_us * 1e-6 > w.worst_tick_total_s:
                w.worst_tick_total_s, w.worst_tick_total_bus_us = work.seconds("flash") + bus_us * 1e-6, bus_us
            w.tick_cycles.append(work.cycles)
            if work.cycles > w.worst_tick.cycles:
                w.worst_tick = work
                w.worst_tick_profile = [(f, c) for f, c in r.by_function.most_common(40)
                                        if f not in exclude and not f.startswith("bench_")][:12]
        elif kind in ("slice", "slice+command"):
            w.windows.setdefault(plan_step, Work()).add(work)
            w.slices[plan_step] = w.slices.get(plan_step, 0) + 1
            if kind == "slice" and work.cycles > w.worst_slice.cycles:
                w.worst_slice = work
                w.worst_slice_at = f"window {plan_step}, slice {w.slices[plan_step]}: {slice_kind(r)}"
        plan_step = pstep
        if gate_off and not gate_done and state == STATE_PLANNING:   # PLAN has configured the planner
            tgt.call("bench_fw_send", CMD_GATE_OFF, counted=False)
            gate_done = True
        # the poll's CPU time on the clock, then (nothing more to do) on to the next tick
        dt = int(-(-work.cycles // (F_CPU_HZ // 1_000_000)))
        if kind == "idle":
            dt = max(dt, wait_us, 1)
        tgt.call("bench_fw_advance", dt, counted=False)
        tgt.call("bench_fw_drain", 0, counted=False)
        sim_us += dt
        if sim_us >= next_keepalive:
            tgt.call("bench_fw_send", CMD_STATUS, counted=False)
            next_keepalive += KEEPALIVE_US
        if not started and state == STATE_READY and ready and (imu_calibrated or not sensors):
            tgt.call("bench_fw_send", CMD_START, counted=False)
            started = True
        if commands and started and _step != last_step and w.commands < len(commands):
            last_step = _step   # a new step plays: the next command, after the last the stop
            nxt = commands[w.commands + 1] if w.commands + 1 < len(commands) else None
            tgt.call("bench_fw_walk", *((v & 0xFFFFFFFF for v in nxt) if nxt else (0, 0, 0)), 0 if nxt else 1,
                     counted=False)
            w.commands += 1
        if started and state == STATE_IDLE:
            break
        if state not in (STATE_PLANNING, STATE_READY, STATE_WALKING, STATE_IDLE):
            raise HarnessError(f"firmware walk ({label}): state {state} at poll {n}")
    else:
        raise HarnessError(f"firmware walk ({label}): not done after {MAX_POLLS:,} polls")
    seen = tgt.call("bench_fw_seen_out", 0).out
    w.seen = dict(zip(SEEN, seen))
    w.tick_late_max_us, w.plans_late, w.steps, w.n_inst, w.inst_us = late_max, plans_late, steps, n_inst, inst_us
    w.sim_s = sim_us / 1e6
    if not w.seen["walk_done"]:
        raise HarnessError(f"firmware walk ({label}): it ended without WALK_DONE ({w.seen})")
    if sensors and (w.estimate_ticks < w.walk_ticks or (app_on(app) and w.balance_ticks == 0)):
        raise HarnessError(f"firmware walk ({label}): the closed loop did not run: the estimate valid in "
                           f"{w.estimate_ticks} and the balance layer active in {w.balance_ticks} of {w.walk_ticks} ticks")
    if w.seen["nacks"]:
        raise HarnessError(f"firmware walk ({label}): the firmware refused {w.seen['nacks']} command(s)")
    return w


def _priced(work: Work) -> dict:
    return {"instr": work.instr, "cycles": work.cycles, "pess": work.pess,
            "s": {m: work.seconds(m) for m in MODELS}}


def as_figures(w: Walk) -> dict:
    """The walk's figures for figures.json (bench-m4's budget lines, the docs)."""
    windows = [{**_priced(w.windows[k]), "slices": w.slices[k]} for k in sorted(w.windows)]
    worst = max(range(len(windows)), key=lambda i: windows[i]["cycles"])
    ticks = sorted(w.tick_cycles)
    return {"label": w.label, "windows": windows, "worst": worst, "step_s": w.n_inst * w.inst_us * 1e-6,
            "worst_slice": {**_priced(w.worst_slice), "at": w.worst_slice_at},
            "worst_tick": _priced(w.worst_tick), "tick_median_cycles": ticks[len(ticks) // 2],
            "tick_profile": w.worst_tick_profile, "ticks": w.ticks, "walk_ticks": w.walk_ticks,
            "balance_ticks": w.balance_ticks, "estimate_ticks": w.estimate_ticks,
            "commands": w.commands, "closed_tick": _priced(w.worst_closed), "tick_total_ms": w.worst_tick_total_s * 1e3,
            "tick_total_bus_us": w.worst_tick_total_bus_us,
            "worst_command": {**_priced(w.worst_command), "at": w.worst_command_at},
            "stack": w.stack, "stack_at": w.stack_at, "seen": w.seen, "tick_late_max_us": w.tick_late_max_us,
            "plans_late": w.plans_late, "steps": w.steps, "n_inst": w.n_inst, "sim_s": w.sim_s}


def app_field(name: str) -> int:
    """The index of an [app] field in the app group (protocol.toml's order)."""
    from marcha.gait.paramfile import app_param_specs

    return [a["name"] for a in app_param_specs()].index(name)


def app_on(app: tuple[tuple[int, int], ...]) -> bool:
    return any(f == app_field("balance") and v for f, v in app)


# the walks bench-m4 runs: the defaults, a full search (the gate off: the GA at every instant) on a
# shorter walk of the default gait ([gait] k 3: 4 windows, the two middle ones whole steps), and the
# closed loop: the sensors wired, the balance layer on with its dead band 0, so that it corrects at
# every tick (the hip and both feet through the leg IK), the defaults' gait
WALKS = (("defaults", "the defaults", {}),
         ("full_search", "full search (the stability gate failing at every instant; [gait] k 3)",
          {"gait": ((2, 3),), "gate_off": True}),
         ("closed_loop", "the closed loop (IMU and soles, the estimate, [app] balance 1 with bal_dead_mm 0)",
          {"sensors": True, "app": "closed"}))
# the commanded walk, run by `make bench-walk` (python -m marcha.bench.walk_m4): not yet within the budget
# lines, so apart from bench-m4's shipped verdicts (docs/performance.md, "Not measured / not done")
COMMANDED = (("commanded", "a commanded walk (WALK at every step, forward, backwards, sideways, turns both ways)",
              {"commands": "changing"}),
             ("commanded_constant", "a commanded walk (WALK 30 mm forward, the same at every step)",
              {"commands": "constant"}))

# the commanded walk's commands, one a step (forward mm, lateral mm, pivot cdeg): each differs from the one
# before (the firmware moves each step's command towards it by at most the [walk] changes)
COMMANDS = ((30, 0, 0), (50, 0, 1000), (40, 5, -1500), (0, -5, 2000), (-30, 0, 0), (-40, 10, -2000), (20, -10, 1500),
            (50, 0, 0))


def _walk_kw(kw: dict) -> dict:
    if kw.get("app") == "closed":
        kw = {**kw, "app": ((app_field("balance"), 1), (app_field("bal_dead_mm"), 0))}
    if kw.get("commands") == "changing":
        kw = {**kw, "commands": COMMANDS}
    if kw.get("commands") == "constant":
        kw = {**kw, "commands": ((30, 0, 0),) * len(COMMANDS)}
    return kw


def run_walks(tgt: Target, map_path: Path, p, walks=WALKS) -> dict:
    """Every walk of walks (default WALKS) on the chip: the figures by walk, each window's row printed."""
    from marcha.bench.report import fmt_t

    out = {}
    for key, label, kw in walks:
        w = as_figures(walk(tgt, map_path, label, **_walk_kw(kw)))
        out[key] = w
        p("")
        p(f"  the firmware on the chip, {label}: {w['steps']} steps of {w['n_inst']} instants, {w['ticks']} ticks, "
          f"{w['sim_s']:.2f} s simulated; LOG {w['seen']['logs']} records ({w['seen']['optimized_logs']} optimized, "
          f"{w['seen']['late_logs']} late, {w['seen']['degraded_logs']} degraded), {w['seen']['tick_late']} TICK_LATE, "
          f"{w['seen']['plan_late']} PLAN_LATE, ticks at most {w['tick_late_max_us']} us behind")
        for i, ww in enumerate(w["windows"]):
            p(f"    window {i}: {ww['slices']:>4} slices {ww['instr']:>12,} instr  {fmt_t(ww['instr'], ww['cycles'], ww['pess'])}")
        s, t, c = w["worst_slice"], w["worst_tick"], w["worst_command"]
        p(f"    longest slice: {s['instr']:,} instr  {fmt_t(s['instr'], s['cycles'], s['pess'])}  ({s['at']})")
        p(f"    longest servo tick (lib/app's tick: interpolation, sag feedback, bus, LOG): {t['instr']:,} instr  "
          f"{fmt_t(t['instr'], t['cycles'], t['pess'])}; median {w['tick_median_cycles'] / F_CPU_HZ * 1e3:.2f} ms")
        p("      by function: " + ", ".join(f"{f} {n:,}" for f, n in w["tick_profile"]))
        if w["walk_ticks"] and w["estimate_ticks"]:
            cl = w["closed_tick"]
            p(f"    the closed loop: the estimate valid in {w['estimate_ticks']} and the balance layer correcting in "
              f"{w['balance_ticks']} of {w['walk_ticks']} walking ticks; its own code in a tick at most {cl['instr']:,} "
              f"instr  {fmt_t(cl['instr'], cl['cycles'], cl['pess'])}")
        p(f"    worst servo tick, CPU (flash model) + bus time: {w['tick_total_ms']:.2f} ms "
          f"({w['tick_total_bus_us']} us of it on the buses)")
        p(f"    longest poll with a host command: {c['instr']:,} instr  {fmt_t(c['instr'], c['cycles'], c['pess'])}  ({c['at']})")
        p(f"    deepest stack (painted): {w['stack']:,} B ({w['stack_at']})")
    return out


def window_compat(w: dict) -> dict:
    """The default walk's worst window and slice in the form of figures["window"] (the docs' regions)."""
    ww, s = w["windows"][w["worst"]], w["worst_slice"]
    return {"n": len(w["windows"]), "worst": w["worst"], "instr": ww["instr"], "cycles": ww["cycles"],
            "pess": ww["pess"], "slices": ww["slices"], "step_s": w["step_s"], "slice_instr": s["instr"],
            "slice_cycles": s["cycles"], "slice_pess": s["pess"], "slice_kind": s["at"]}
