"""The Cortex-M4 benchmark harness (make bench-m4) runs and agrees with the native build.

Builds the bench ELF and its native twin with the Makefile's rules into a temporary build
directory, runs a few inputs in the emulator and checks: the instruction count is real (the
same call twice gives the same count, a pose costs more than a few hundred and less than a
million instructions), the outputs equal the native build's, the painted-stack high-water mark is
non-zero and below the RAM, and the Thumb-2 length decoder counts a known sequence right.
No timing is asserted (speed figures come from `make bench-m4`, never from tests).
"""
import subprocess
from pathlib import Path

import pytest

from marcha.bench import m4 as bench_m4

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    build = tmp_path_factory.mktemp("bench")
    targets = [f"{build}/bench_m4/bench.elf", f"{build}/bench_m4/bench_native"]
    subprocess.run(["make", "-s", "-C", str(REPO), f"BUILD={build}", *targets], check=True,
                   capture_output=True, text=True)
    return Path(targets[0]), Path(targets[1])


def test_thumb2_length_decoder():
    # movs r0,#1 (16-bit); smull r0,r1,r2,r3 (32-bit: 0xfb82 0x0103); bx lr (16-bit)
    code = bytes([0x01, 0x20, 0x82, 0xFB, 0x03, 0x01, 0x70, 0x47])
    assert bench_m4.thumb_instruction_count(code) == 3


def test_emulated_pose_matches_native_and_counts_instructions(built):
    elf, native = built
    tgt = bench_m4.Target(elf)
    nat = bench_m4.native_outputs(native)
    for idx in (0, 1, 5):
        run = tgt.call("bench_pose", idx)
        assert run.out == nat[("pose", idx)], f"pose {idx}: Cortex-M4 and native outputs differ"
        assert len(run.out) == 48
        assert 300 < run.instructions < 1_000_000
        assert 0 < run.stack_bytes < bench_m4.RAM_SIZE
        assert run.by_function["model_pose"] > 0
        again = tgt.call("bench_pose", idx)
        assert again.instructions == run.instructions and again.out == run.out


def test_emulated_fitness_matches_native(built):
    elf, native = built
    tgt = bench_m4.Target(elf)
    nat = bench_m4.native_outputs(native)
    for idx in (0, 7):
        tgt.call("bench_fitness_setup", idx)
        run = tgt.call("bench_fitness", idx)
        assert run.out == nat[("fitness", idx)]
        assert run.out[0] > 0  # the stand-in's reference is off the pose by a few mm


def test_accuracy_case_is_within_budget_on_the_zero_pose(built):
    elf, _ = built
    tgt = bench_m4.Target(elf)
    errs = bench_m4.accuracy_errors(tgt.call("bench_accuracy", 0).out)
    assert max(errs.values()) < bench_m4.BUDGET_ACCURACY_UM


def test_ga_fitness_case_matches_native_and_static_stack_bounds_the_painted_one(built):
    elf, native = built
    tgt = bench_m4.Target(elf)
    nat = bench_m4.native_outputs(native)
    tgt.call("bench_ga_setup")
    run = tgt.call("bench_ga_fitness", 0)
    assert run.out == nat[("ga_fitness", 0)]
    assert run.by_function["ga_fitness"] > 0
    # the call-graph walk (gcc -fcallgraph-info=su) is an upper bound of what the code really used
    obj_dir = elf.parent / "obj"
    bounds = bench_m4.static_stack_bounds(obj_dir, ["bench_ga_fitness", "bench_pose"])
    for entry, painted in (("bench_ga_fitness", run.stack_bytes), ("bench_pose", tgt.call("bench_pose", 2).stack_bytes)):
        n, chain, _unknown = bounds[entry]
        assert chain[0] == entry and n >= painted > 0, (entry, n, painted, chain)


def test_cycle_model_of_a_known_block():
    # movs 1, ldr 2, smull 1, udiv 12 (worst), ldm of 3 regs 1+3, pop {r4, r5, pc} 1+3 + refill 3
    block = [("movs", "r0, #1"), ("ldr", "r1, [r2, #4]"), ("smull", "r0, r1, r2, r3"), ("udiv", "r0, r0, r1"),
             ("ldm.w", "r0, {r1, r2, r3}"), ("pop", "{r4, r5, pc}")]
    assert bench_m4.m4_block_cycles(block) == 1 + 2 + 1 + 12 + 4 + 7
    # a conditional branch closing the block is taken as taken (1 + refill); inside, not
    assert bench_m4.m4_block_cycles([("adds", "r0, #1"), ("bne", "#0x100")]) == 1 + 1 + bench_m4.REFILL
    assert bench_m4.m4_block_cycles([("bne", "#0x100"), ("adds", "r0, #1")]) == 2


def test_servo_tick_and_gait_accuracy_cases_match_native(built):
    elf, native = built
    tgt = bench_m4.Target(elf)
    nat = bench_m4.native_outputs(native)
    tgt.call("bench_servo_setup", 0)
    run = tgt.call("bench_servo_tick", 0)
    assert run.out == nat[("servo_tick", 0)]
    n = run.out[0]
    # FF FF, ID FE, LEN, SYNC_WRITE 83, addr 1E, 2 bytes each, 10 x (id, lo, hi), checksum
    assert n == 2 + 1 + 1 + 1 + 2 + 10 * 3 + 1 == len(run.out) - 1
    assert run.out[1:4] == [0xFF, 0xFF, 0xFE] and run.out[5] == 0x83
    for idx in (0, 40, 120):
        r = tgt.call("bench_gait_accuracy", idx)
        assert r.out == nat[("gait_accuracy", idx)]
        assert max(bench_m4.accuracy_errors(r.out).values()) < bench_m4.BUDGET_ACCURACY_UM


def test_firmware_core_is_linked_and_its_stack_bound_covers_the_planner(built):
    elf, _ = built
    tgt = bench_m4.Target(elf)
    assert tgt.has("fw_poll") and tgt.has("app_poll")
    obj_dir = elf.parent / "obj"
    bounds = bench_m4.static_stack_bounds(obj_dir, ["ga_run_instant"], any_indirect=["fw_poll"])
    n_fw, chain, _ = bounds["fw_poll"]
    assert chain[0] == "fw_poll"
    # the planner port's slice runs a GA instant below app_poll: the firmware's bound must hold it
    assert n_fw > bounds["ga_run_instant"][0] > 0


def test_fmc_model_cache_and_speculation_buffer(built):
    """The flash model's FMC: a cold sequential run misses once and then hits the speculation
    buffer; a line read again hits the cache; a fifth line of one set evicts the least recently
    used (4 ways x 8 sets of 64-bit lines, K20 reference manual, docs/performance.md)."""
    elf, _ = built
    tgt = bench_m4.Target(elf)
    tgt._sets = [[] for _ in range(bench_m4.FMC_SETS)]
    tgt._spec = -1
    for c in (tgt._miss, tgt._spec_hits, tgt._hits, tgt._spec_stall):
        c.clear()
    key = (0, 0)
    base = 0x1000 >> bench_m4.FMC_LINE_SHIFT
    for k in range(4):
        tgt._fmc(base + k, key, 1)          # 1 cycle spent on each line: the buffer's read stalls 2
    assert (tgt._miss[key], tgt._spec_hits[key], tgt._hits[key]) == (1, 3, 0)
    assert tgt._spec_stall[key] == 3 * (bench_m4.FMC_RATIO - 1)
    tgt._fmc(base, key, 5)
    assert tgt._hits[key] == 1
    # lines base, base+8, ..., base+32 share a set: fill its 4 ways, use base again, then the
    # fifth line evicts base+8 (the least recently used), not base
    for k in (8, 16, 24):
        tgt._fmc(base + k, key, 5)
    tgt._fmc(base, key, 5)
    assert tgt._hits[key] == 2
    tgt._fmc(base + 32, key, 5)
    tgt._fmc(base, key, 5)
    assert tgt._hits[key] == 3
    misses = tgt._miss[key]
    tgt._fmc(base + 8, key, 5)
    assert tgt._miss[key] == misses + 1
    assert bench_m4.FMC_RATIO == 3 and bench_m4.FMC_SETS * bench_m4.FMC_WAYS * 8 == 256


def test_flash_model_prices_stalls_between_the_ends(built):
    elf, native = built
    tgt = bench_m4.Target(elf)
    nat = bench_m4.native_outputs(native)
    tgt.call("bench_ga_setup")
    tgt.call("bench_ga_default_setup", 0)
    run = tgt.call("bench_ga_fitness_default", 0)
    assert run.out == nat[("ga_fitness_default", 0)]
    assert run.fmc_miss > 0 and run.fmc_spec > 0
    # the flash model adds stalls to the TRM timings (minus not-taken branches); the pessimistic
    # end takes every branch and prices every flash read outside the cache at the worst stall
    assert run.pess >= run.zero_wait + bench_m4.FMC_MISS_STALL_WORST * (run.fmc_miss + run.fmc_spec)
    assert run.zero_wait < run.cycles < run.pess
    legs = tgt.call("bench_ga_default_legs", 0).out
    assert legs == nat[("ga_default_legs", 0)] and legs[1] > 0   # a tilted sole: the rate limit binds


def test_planner_window_slices_match_native(built):
    elf, native = built
    tgt = bench_m4.Target(elf)
    nat = bench_m4.native_outputs(native)
    b = tgt.call("bench_plan_begin", 0)
    assert b.out == nat[("plan_begin", 0)] and b.out[0] == 0 and b.out[2] > 0
    kinds = []
    for k in range(6):
        r = tgt.call("bench_plan_slice", k)
        assert r.out == nat[("plan_slice", k)]
        assert r.cycles > r.instructions
        kinds.append(r.out[2])
    assert kinds[0] == 3   # the defaults' hip correction (correct 2) comes before the window's first GA instant


def test_planner_window_takes_a_given_gait(built):
    """marcha search bench: the planner port configured with the defaults plans the default gait
    slice for slice; another gait plans its own windows; a set the firmware refuses is reported."""
    from marcha.bench import plan_m4
    from marcha.gait import params as P
    from marcha.gait.paramfile import ParamFile, defaults_param_file
    elf, native = built
    nat = bench_m4.native_outputs(native)
    tgt = bench_m4.Target(elf)
    d = defaults_param_file()
    assert plan_m4.configure(tgt, d) == nat[("plan_begin", 0)]
    plan_m4.begin(tgt, 0)
    for k in range(3):
        assert tgt.call("bench_plan_slice", k).out == nat[("plan_slice", k)]
    g = P.make("gait", {**d.params.gait.as_dict(), "samples_per_step": 40, "T": 0.6, "Tsd": 0.15, "Tss": 0.45, "k": 20})
    tgt = bench_m4.Target(elf)
    rc, windows, n, period_us = plan_m4.configure(tgt, ParamFile("t", P.ParamSet(g, d.params.ga), d.app))
    assert (rc, n, period_us) == (0, 40, 15000) and windows > nat[("plan_begin", 0)][1]
    plan_m4.begin(tgt, 0)
    r = tgt.call("bench_plan_slice", 0)
    assert r.out[0] >= 0 and r.out[2] == 3   # its hip correction first
    wire = d.wire_values()
    wire["gait"][[s.name for s in P.SPECS["gait"]].index("Tsd")] += 1    # Tss + Tsd != T

    class Refused:
        def wire_values(self):
            return wire
    with pytest.raises(bench_m4.HarnessError, match="refused the parameters"):
        plan_m4.configure(bench_m4.Target(elf), Refused())


def test_painted_stack_depths_are_true(built):
    """The stack runs from the top of the chip's RAM down to the firmware's statics (the harness's
    data lives in a region of its own): a case that writes n bytes of stack down to a known address
    reads back as exactly the depth from the stack top to that address; the firmware's planner
    depths are those of a real call chain (above 1 KB, below the static call-graph bound), not the
    few hundred bytes left under statics that filled the RAM."""
    elf, native = built
    tgt = bench_m4.Target(elf)
    assert tgt.stack_top == bench_m4.RAM_BASE + bench_m4.RAM_SIZE
    assert tgt.stack_top - tgt.stack_floor > 32 * 1024        # the firmware's statics below, nothing else
    for n in (64, 1000, 4096):
        run = tgt.call("bench_stack_probe", n)
        lowest = run.out[0] & 0xFFFFFFFF
        assert run.out[1] == n
        assert run.stack_bytes == tgt.stack_top - lowest, (n, run.stack_bytes, tgt.stack_top - lowest)
        assert run.stack_bytes >= n
    obj_dir = elf.parent / "obj"
    nat = bench_m4.native_outputs(native)
    tgt.call("bench_ga_setup")
    run = tgt.call("bench_ga_instant_ik", 0)
    assert run.out == nat[("ga_instant_ik", 0)]
    bound = bench_m4.static_stack_bounds(obj_dir, ["bench_ga_instant_ik"])["bench_ga_instant_ik"][0]
    assert 1024 < run.stack_bytes <= bound, (run.stack_bytes, bound)


def test_bench_planner_window_is_the_firmwares(built):
    """The bench's planner window case (bench_plan_begin / bench_plan_slice: the planner port called
    slice by slice) plans window 0 exactly as the firmware does when it runs itself on the chip
    (fw_init, HELLO, TORQUE, PLAN, then fw_poll until READY, on the emulator's clock): every instant's
    joints, CoM, ZMP, fitness and flags equal. A bench case that drifted from lib/app's planner fails."""
    from marcha.bench import fw_m4
    elf, native = built
    nat = bench_m4.native_outputs(native)
    tgt = bench_m4.Target(elf)
    tgt.start_clock("bench_fw_cpu_cycles", ("bench_fw_cycles",), set())
    tgt.call("bench_fw_boot", 0, counted=False)
    tgt.call("bench_fw_init", 0)
    for c in (fw_m4.CMD_HELLO, fw_m4.CMD_TORQUE, fw_m4.CMD_PLAN):
        tgt.call("bench_fw_send", c, counted=False)
    for n in range(20_000):
        r = tgt.call("bench_fw_poll", n)
        state, ready, wait_us = r.out[0], r.out[6], r.out[7]
        busy = r.by_function.get("app_plan_slice") or r.by_function.get("app_servo_tick")
        tgt.call("bench_fw_advance", max(1, int(r.cycles // 72) if busy else wait_us), counted=False)
        if state == fw_m4.STATE_READY and ready:
            break
    else:
        raise AssertionError("the firmware did not plan step 0")
    n_inst = r.out[11]
    fw = [tgt.call("bench_fw_instant", i, counted=False).out for i in range(n_inst)]
    b = tgt.call("bench_plan_begin", 0)
    assert b.out == nat[("plan_begin", 0)] and b.out[2] == n_inst
    for k in range(5000):
        s = tgt.call("bench_plan_slice", k, counted=False)
        if s.out[0] >= n_inst:
            break
    bench = [tgt.call("bench_plan_instant", i, counted=False).out for i in range(n_inst)]
    assert [x[:-2] + x[-1:] for x in bench] == [x[:-2] + x[-1:] for x in fw]   # all but the step field
    assert all(x[-2] == 0 for x in fw) and any(x[-1] & 0x03 for x in fw)      # window 0, planned instants


def test_ram_line_counts_every_static(built):
    """The whole-image RAM line: the link's RAM sections read from an ELF (what it does with a
    PlatformIO image) give the bench image's .data + .bss; the Arduino glue's layout in the bench
    (bench_firmware.c) has the fields of lib/dynamixel_teensy's dxl_teensy_port_t, in order."""
    import re
    from marcha.bench import budgets
    elf, _ = built
    sizes = bench_m4.section_sizes(elf)
    assert budgets.pio_image_ram(elf) == sizes.get(".data", 0) + sizes[".bss"]   # the harness's region apart
    header = (REPO / "lib/dynamixel_teensy/include/dxl_port_teensy.h").read_text(encoding="utf-8")
    mirror = (REPO / "test/bench_m4/bench_firmware.c").read_text(encoding="utf-8")
    fields = lambda body: re.findall(r"(\w+)\s*;", body)
    real = fields(re.search(r"typedef struct \{([^}]*)\} dxl_teensy_port_t;", header).group(1))
    bench = fields(re.search(r"typedef struct \{([^}]*)\} bench_teensy_port_layout_t;", mirror).group(1))
    assert real == bench == ["serial", "baud", "dir_pin", "half_duplex", "port"]
    sensors = (REPO / "lib/sensors_teensy/include/sensors_teensy.h").read_text(encoding="utf-8")
    for real_name, bench_name in (("sensors_teensy_i2c_t", "bench_sensors_i2c_layout_t"),
                                  ("sensors_teensy_adc_t", "bench_sensors_adc_layout_t")):
        real = re.search(rf"typedef struct \{{([^}}]*)\}} {real_name};", sensors).group(1)
        real = re.sub(r"/\*.*?\*/", "", real, flags=re.S)
        bench = re.search(rf"typedef struct \{{([^}}]*)\}} {bench_name};", mirror).group(1)
        norm = lambda body: [" ".join(l.replace("TwoWire *", "void *").split()) for l in body.strip().splitlines()
                             if l.strip() and not l.strip().startswith("/*")]
        assert norm(real) == norm(bench), (real_name, norm(real), norm(bench))
    figures = {"groups": {"firmware (marcha_fw.c)": {"ram": 1000, "flash": 0}, "lib/gait": {"ram": 648, "flash": 0},
                          "harness (test/bench_m4)": {"ram": 9999, "flash": 0}, "newlib-nano": {"ram": 0, "flash": 0}},
               "walks": {"a": {"stack": 2000}, "b": {"stack": 2100}}, "fw_stack": 5000}
    ram = budgets.image_ram(figures, (40, 36), pio_elf=None)
    assert ram["statics"] == 1648 + 76 + budgets.TEENSY_CORE_RAM + budgets.TEENSY_NEWLIB_RAM + budgets.TEENSY_WIRE_RAM
    assert ram["stack"] == 2100 + budgets.CORE_CALL_FRAMES and ram["irq"] == 3 * (36 + 96)
    assert ram["total"] == ram["statics"] + ram["stack"] + ram["irq"] and ram["budget"] == 49_152


def test_closed_loop_walk_runs_the_sensors_and_the_balance_layer(built):
    """The bench's closed-loop walk (bench_fw_boot(1): the IMU and soles ports on lib/sensor_sim) runs
    the whole closed loop at the firmware's servo tick: SET_PARAMS queued before a poll build on each
    other (balance 1 and bal_dead_mm 0 both reach the firmware), the gyro calibrates while the robot
    stands, and once walking every tick has a valid estimate and the balance layer moves the goals
    (its active flag; the leg IK of its offsets, the estimator and the law in the tick's profile)."""
    from marcha.bench import fw_m4
    elf, _ = built
    tgt = bench_m4.Target(elf)
    tgt.start_clock("bench_fw_cpu_cycles", ("bench_fw_cycles",), set())
    tgt.call("bench_fw_boot", 1, counted=False)
    tgt.call("bench_fw_init", 0)
    bal, dead = fw_m4.app_field("balance"), fw_m4.app_field("bal_dead_mm")
    for c in (fw_m4.CMD_HELLO, fw_m4.CMD_TORQUE, fw_m4.CMD_SET_APP | (bal << 24) | (1 << 8),
              fw_m4.CMD_SET_APP | (dead << 24), fw_m4.CMD_PLAN):
        tgt.call("bench_fw_send", c, counted=False)
    started, planned, walking, profiles, sim_us, keepalive = False, False, [], [], 0, fw_m4.KEEPALIVE_US
    for n in range(30_000):
        r = tgt.call("bench_fw_poll", n)
        state, ready, wait_us, active, est_flags, calibrated = r.out[0], r.out[6], r.out[7], r.out[14], r.out[15], r.out[16]
        planned = planned or state != fw_m4.STATE_IDLE
        assert state in (fw_m4.STATE_PLANNING, fw_m4.STATE_READY, fw_m4.STATE_WALKING) or not planned, (n, state)
        tick = bool(r.by_function.get("app_servo_tick"))
        busy = tick or r.by_function.get("app_plan_slice")
        dt = max(1, int(r.cycles // 72) if busy else wait_us)
        tgt.call("bench_fw_advance", dt, counted=False)
        tgt.call("bench_fw_drain", 0, counted=False)
        sim_us += dt
        if sim_us >= keepalive:   # the host's keep-alive (the link times out after 1 s)
            tgt.call("bench_fw_send", fw_m4.CMD_STATUS, counted=False)
            keepalive += fw_m4.KEEPALIVE_US
        if not started and state == fw_m4.STATE_READY and ready and calibrated:
            tgt.call("bench_fw_send", fw_m4.CMD_START, counted=False)
            started = True
        if tick and state == fw_m4.STATE_WALKING:
            walking.append((active, est_flags))
            profiles.append(r.by_function)
            if len(walking) == 20:
                break
    else:
        raise AssertionError(f"the closed-loop walk did not reach 20 walking ticks (started {started})")
    assert all(a == 1 and f & fw_m4.EST_ATTITUDE_COM == fw_m4.EST_ATTITUDE_COM for a, f in walking), walking
    assert all(p.get("est_update") and p.get("bal_step") and p.get("ga_leg_ik") for p in profiles)
