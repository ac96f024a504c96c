"""The figure regions of the docs (marcha.codegen.docs): where each sits, its template and where
its figures come from. A template's ``{field:spec}`` is one figure; everything else is text the doc
must carry word for word."""
from __future__ import annotations

from marcha.codegen import doc_measured, doc_sources
from marcha.codegen import sensors_doc as SD
from marcha.codegen.doc_template import REPO, Region, Tol

SIM_CLOCK = Tol(rel=0.25)       # SITL simulated time and ticks: the clock runs 1:1 while the app works


def _upload():
    return doc_sources.upload_errors()


def _walk():
    return doc_sources.walk_records()


def _opt():
    return doc_sources.optimizer_figures()


def _cur():
    return doc_sources.current_figures()


def _bench():
    return doc_measured.bench_figures()


def _test_counts():
    import re
    c = sum(len(re.findall(r"^\s*RUN_TEST\(", p.read_text(encoding="utf-8"), re.M))
            for p in sorted((REPO / "test/test_gait_optimizer").glob("*.c")))
    py = {n: len(re.findall(r"^def test_", (REPO / f"host/tests/{n}.py").read_text(encoding="utf-8"), re.M))
          for n in ("test_optimizer", "test_optimizer_newton")}
    return {"c": c, "py": py["test_optimizer"], "newton": py["test_optimizer_newton"]}


def _walk_latency():
    from marcha.gait import ring
    from marcha.gait.reference import cart_table_kernel
    p = doc_sources._ps_default()
    lo, hi = ring.latency_steps(p.gait, p.ga.correct)
    plo, _ = ring.latency_steps(p.gait, 0)
    _, k = cart_table_kernel(p.gait)
    return {"lat": lo if lo == hi else f"{lo}..{hi}", "corr": p.ga.correct, "plain": plo, "k": k,
            "k_s": k * p.gait.T / p.gait.samples_per_step, "p": (k + 1) // 2}


REGIONS: list[Region] = [
    # ---------------------------------------------------------------- docs/hardware.md, the lockstep's sizes
    Region("docs/hardware.md", "fsr-counts", SD.FSR_TABLE, SD.fsr_table),
    Region("docs/hardware.md", "imu-filters", SD.IMU_TABLE, SD.imu_table),
    Region("docs/physics.md", "lockstep-sizes", SD.LOCKSTEP_SIZES, SD.lockstep_sizes),
    # ---------------------------------------------------------------- docs/usage.md
    Region("docs/usage.md", "drive-summary", doc_measured.DRIVE, doc_measured.drive, measured=True,
           tol={"h_yaw": Tol(abs=3.0), "t_end": Tol(rel=0.05), "t_path": Tol(rel=0.05)}, source="make drive"),
    Region("docs/gait.md", "drive-steady", "{table}", doc_measured.drive_steady, measured=True,
           source="python -m marcha.inloop.drive"),
    # the measured ZMP (the SITL's simulated soles on the physics world) moves from run to run as the walk does:
    # three runs, mean 9.61 / 10.07 / 9.87 mm, max 42 / 102 / 95 mm and the smallest margin 0.5 / -66 / -59 mm
    # (a record at a touchdown, where the contact chatters within the tick, puts the max and the margin anywhere)
    Region("docs/usage.md", "demo-summary", doc_measured.DEMO, doc_measured.demo, measured=True,
           tol={"m_mean": Tol(abs=2.0), "m_in": Tol(abs=2.0), "m_max": Tol(abs=100.0), "m_margin": Tol(abs=100.0)},
           source="make demo"),
    # x, y, yaw: with the defaults' sag feedback (sag_fb 100) the SITL walk varies from run to run
    # (three runs before the planner's standing-pose fix: y 11.0 / 11.1 / 12.9 mm, x 88.1..89.2 mm), likely as the
    # present-position reads it fits follow the SITL's real-time scheduling
    Region("docs/usage.md", "demo-physics", doc_measured.DEMO_PHYSICS, doc_measured.demo_physics, measured=True,
           tol={"t": Tol(abs=0.05), **{k: Tol(abs=1.0) for k in ("h", "roll", "pitch")},
                **{k: Tol(abs=3.0) for k in ("x", "y", "yaw")}},
           source="make demo"),
    Region("docs/usage.md", "servo-table", doc_measured.SERVO_TABLE, doc_measured.servo_table, measured=True,
           tol={"p9": Tol(abs=2), "p14": Tol(abs=2)}, source="marcha info on the SITL"),
    Region("docs/usage.md", "upload-errors", "\n```\nError: {lp}\nError: {tsd}\nError: {sps}\n```\n", _upload),
    Region("docs/usage.md", "firmware-max", "the firmware plans at most {fw_max} instants per step", _walk),
    Region("docs/usage.md", "walk-records", "{steps} steps of {sps} samples are {records} records", _walk),
    Region("docs/usage.md", "instant-period", "{period_ms:g} ms x 72 MHz", _walk),
    Region("docs/usage.md", "log-example", """
```
# marcha walk log
# port: /dev/ttyACM0
# ...metadata: firmware, steps, samples_per_step, log_every, gait_c_values, app_c_values, budget_cycles,
# ...cycles_unit, cycles_hz, cycles_source (the device's unit of the cycles column)...
index,time_us,step,instant,flags,zmp_ref_x_um,zmp_ref_y_um,zmp_before_x_um,...
0,10000,0,0,1,0,0,...
# event: PLAN_LATE detail 0 value 3 t 3020000 us
# records_received: {records}
# records_produced: {records}
# records_lost: 0
# records_dropped: 0
# end: walk done: {records} records, 1 plan(s) late
```
""", _walk),
    # ---------------------------------------------------------------- docs/gait.md
    Region("docs/gait.md", "walk-latency",
           "a command takes effect {lat} steps after the step that plays when it arrives on the defaults "
           "(`[ga] correct` = {corr}; {plain} without the hip correction); the cart-table kernel reaches "
           "K = {k} samples ({k_s:.2f} s), the correction's P = {p}", _walk_latency),
    # ---------------------------------------------------------------- docs/firmware.md
    Region("docs/firmware.md", "sample-period", "{period_ms:g} ms apart by default: {sps} per {T:g} s step",
           lambda: {**doc_sources.walk_records(), "T": doc_sources._ps_default().gait.T}),
    Region("docs/firmware.md", "param-record",
           "`lib/param_store` keeps two slots of {slot} bytes at EEPROM addresses 0 and {slot} (of the Teensy's\n"
           "{eeprom}). A record is magic, layout version ({layout}), save number (u32), the group counts, the values\n"
           "({gait} gait, {ga} GA, {app} app: {bytes} bytes)", doc_sources.param_record),
    Region("docs/firmware.md", "smoothing-slices", """
- **Cost of a smoothing slice on the chip**: measured on the emulated Cortex-M4 by `make bench-m4`
  (`marcha.bench.app_m4`, cases `bench_app_setup`/`bench_app_slice` in `test/bench_m4/bench_app.c`:
  the real planner port's slices after a window's GA, on window 1 of the gait's reference poses
  with a 1 deg ripple):

  | window | slice | instructions | 72 MHz, CPI 1.25 | flash model |
  |---|---|---:|---:|---:|
  | default (n = {app0_n}, h = {app0_h}) | one joint (x10) | {app0_joint:,} | {app0_joint_ms:.2f} ms | {app0_joint_cm_ms:.2f} ms |
  | at the work bound (n = {app1_n}, h = {app1_h}, n x h = {app1_nh}) | one joint (x10) | {app1_joint:,} | {app1_joint_ms:.2f} ms | {app1_joint_cm_ms:.2f} ms |
  | both | CoM/ZMP of 16 instants | {app_batch:,} | {app_batch_ms:.2f} ms | {app_batch_cm_ms:.2f} ms |

  This agrees with the figure of `ga_smooth_fourier` ({fourier:,} instructions for 8 x 100 samples
  x 10 harmonics: {fourier_per:.0f} per sample and harmonic, plus the trend). Every smoothing slice stays below
  a joint-gene GA instant ({ga_instant:,} instructions, {ga_instant_ms:.2f} ms / {ga_instant_cm_ms:.2f} ms, docs/performance.md), which the
  planner runs over several slices: each smoothing slice fits the 7.2 ms a tick leaves after the servo bus. A window needs n + 10 + ceil(n / 16) slices ({app0_slices} for the default
  window) in n x sample period / 10 ms ticks: at about one slice per tick on the chip the
  sample period must stay well above 10 ms.
""", _bench, measured=True, source="make bench-m4"),
    Region("docs/testing.md", "m4-tests", doc_measured.M4_TESTS, doc_measured.m4_tests, measured=True,
           source="make m4-tests"),
    Region("docs/firmware.md", "firmware-m4-size", "Figures of `make firmware-m4` (arm-none-eabi-gcc\n"
           "{gcc}): text {text_kb:.1f} KB, data {data_kb:.1f} KB, bss {bss_kb:.1f} KB (application state `app` {app_kb:.1f} KB;\n"
           "planner with GA workspace and the smoothing's per-instant hip and ZMP coefficients {planner_kb:.1f} KB;\n"
           "USB ring {ring_kb:.0f} KB; servo bus {bus_kb:.1f} KB); stack not included", doc_measured.firmware_m4, measured=True,
           source="make firmware-m4"),
    Region("docs/firmware.md", "sitl-walk", "\n```\n" + doc_measured.SITL_WALK + "```\n\n\"after\" is the smoothed pose's ZMP "
           "(every window smoothed, default harmonics 10).\n", doc_measured.sitl_walk, measured=True,
           tol={"ticks": SIM_CLOCK, "sim_s": SIM_CLOCK}, source="make sitl-walk"),
    # ---------------------------------------------------------------- docs/sensors.md
    Region("docs/sensors.md", "sense-bench", """
`make bench-sense` (`test/bench_m4/bench_sense.c`, `marcha.bench.sense_m4`) [chip]: the IMU's decode, the soles' update
and the estimator at one tick, standing on both feet: {instr:,} instructions, {ms:.2f} ms on the flash model ({share:.2f} % of the
10 ms tick; {lo:,} .. {hi:,} over its {n} cases), stack {stack:,} B. RAM: est_t {est_t} B, soles_t {soles_t} B,
mpu6050_t {mpu6050_t} B; lib/app's share in `app_t` {app_sense_t} B. The I2C burst itself is bus time: 14 bytes at 400 kHz, about
0.4 ms, blocking with `Wire`.
""", doc_measured.sense_bench, measured=True, source="make bench-sense"),
    # ---------------------------------------------------------------- docs/dynamixel.md
    Region("docs/dynamixel.md", "bench-dxl", doc_measured.BENCH_DXL, doc_measured.bench_dxl, measured=True, source="make bench-dxl"),
    Region("docs/dynamixel.md", "bench-dxl-positions", doc_measured.BENCH_DXL_POS, doc_measured.bench_dxl_positions,
           measured=True, source="make bench-dxl"),
    # ---------------------------------------------------------------- docs/optimizer.md
    Region("docs/optimizer.md", "test-counts", "`test/test_gait_optimizer` ({c} C tests), `host/tests/test_optimizer.py`\n"
           "({py}) and `host/tests/test_optimizer_newton.py` ({newton}, the Newton hip measurement tool)", _test_counts),
    Region("docs/optimizer.md", "current-defaults", """**Current defaults** (`data/params.toml`: cart-table hip,
{sps} samples per step, Ep 10 mm, the ZMP under the sole Zy 10, Zx 20 mm, `[ga]` W 4, w_tilt 10, track 1 and the
played-consistent set: correct 2, fitness 1, warm_start 0, max_step 1; {n} instants), `marcha optimize`: ZMP error {cur_zmp_mean_mm:.2f} / {cur_zmp_max_mm:.2f} mm,
{cur_inside_pct:.0f} % inside (min margin {cur_margin_min_mm:+.2f} mm), foot error {cur_foot_mean_mm:.2f} / {cur_foot_max_mm:.2f} mm, tilt
{cur_tilt_mean_deg:.2f} / {cur_tilt_max_deg:.2f}°, **joint step {cur_jump_max_deg:.2f}°**, {cur_evals_mean:.1f} / {cur_evals_max} evaluations per instant.""",
           _cur),
    Region("docs/records/optimizer.md", "defaults-table", """
| variant | ZMP err mean / max mm | inside, min margin | foot err mean / max mm | tilt mean / max deg | max joint step deg | evals mean / max |
|---|---|---|---|---|---|---|
| faithful GA (`faithful.toml`), cart-table hip | {faith_zmp_mean_mm:.2f} / {faith_zmp_max_mm:.2f} | {faith_inside_pct:.0f} %, {faith_margin_min_mm:+.2f} | {faith_foot_mean_mm:.2f} / {faith_foot_max_mm:.2f} | {faith_tilt_mean_deg:.2f} / {faith_tilt_max_deg:.2f} | {faith_jump_max_deg:.2f} | {faith_evals_mean:.1f} / {faith_evals_max} |
| previous `[ga]` defaults, cart-table hip (no limit) | {prev_zmp_mean_mm:.2f} / {prev_zmp_max_mm:.2f} | {prev_inside_pct:.0f} %, {prev_margin_min_mm:+.2f} | {prev_foot_mean_mm:.2f} / {prev_foot_max_mm:.2f} | {prev_tilt_mean_deg:.2f} / {prev_tilt_max_deg:.2f} | {prev_jump_max_deg:.2f} | {prev_evals_mean:.1f} / {prev_evals_max} |
| + W 4, w_tilt 10, track 1 (`max_step = 0`) | {nolim_zmp_mean_mm:.2f} / {nolim_zmp_max_mm:.2f} | {nolim_inside_pct:.0f} %, {nolim_margin_min_mm:+.2f} | {nolim_foot_mean_mm:.2f} / {nolim_foot_max_mm:.2f} | {nolim_tilt_mean_deg:.2f} / {nolim_tilt_max_deg:.2f} | {nolim_jump_max_deg:.2f} | {nolim_evals_mean:.1f} / {nolim_evals_max} |
| spec hip + limit 1° (`hip_mode = 0`) | {spec_zmp_mean_mm:.2f} / {spec_zmp_max_mm:.2f} | **{spec_inside_pct:.1f} %**, {spec_margin_min_mm:+.2f} | {spec_foot_mean_mm:.2f} / {spec_foot_max_mm:.2f} | {spec_tilt_mean_deg:.2f} / {spec_tilt_max_deg:.2f} | {spec_jump_max_deg:.2f} | {spec_evals_mean:.1f} / {spec_evals_max} |
| **planned-acceleration set**: cart-table hip + limit 1° | **{def_zmp_mean_mm:.2f} / {def_zmp_max_mm:.2f}** | **{def_inside_pct:.0f} %, {def_margin_min_mm:+.2f}** | **{def_foot_mean_mm:.2f} / {def_foot_max_mm:.2f}** | **{def_tilt_mean_deg:.2f} / {def_tilt_max_deg:.2f}** | **{def_jump_max_deg:.2f}** | **{def_evals_mean:.1f} / {def_evals_max}** |
| planned-acceleration set, smoothed ({harmonics} harmonics/cycle) | {sm_zmp_mean_mm:.2f} / {sm_zmp_max_mm:.2f} | {sm_inside_pct:.0f} %, {sm_margin_min_mm:+.2f} | {sm_foot_mean_mm:.2f} / {sm_foot_max_mm:.2f} | {sm_tilt_mean_deg:.2f} / {sm_tilt_max_deg:.2f} | {sm_jump_max_deg:.2f} | – |

Neither part alone does it: without the limit the GA's hip still jumps ({nolim_jump_max_deg:.2f}°), with the
limit on the spec's hip the ZMP cannot follow ({spec_zmp_mean_mm:.2f} mm mean, smallest margin {spec_margin_min_mm:+.2f} mm). Together: ZMP {def_zmp_mean_mm:.2f} mm mean (≤ 10),
{def_inside_pct:.0f} % inside (margin {def_margin_min_mm:+.2f} mm), foot {def_foot_mean_mm:.2f} mm mean (≤ 3), tilt ≤ {def_tilt_max_deg:.2f}° (≤ 2), joint step {def_jump_max_deg:.2f}° (≤ 1),
≤ {def_evals_max} evaluations (≤ 156), and {evals_ratio:.1f}× fewer evaluations than the previous `[ga]` row ({def_evals_mean:.1f} vs {prev_evals_mean:.1f}).
The "before" pose of this reference (human joints at the cart-table hip) has a ZMP error
of {before_zmp_mean_mm:.2f} mm mean and {before_inside_pct:.0f} % inside.

**Seeds.** The maximum tilt is the figure that depends most on the seed (instants where the limit
clamps a leg): seeds {seed} (default) / 1 / 2 / 3 give tilt max {def_tilt_max_deg:.2f} / {seed0_tilt:.2f} / {seed1_tilt:.2f} / {seed2_tilt:.2f}°, ZMP
mean {def_zmp_mean_mm:.2f} / {seed0_zmp:.2f} / {seed1_zmp:.2f} / {seed2_zmp:.2f} mm, at least {seed_inside_min:.1f} % inside, foot mean ≤ {seed_foot_max:.2f} mm, joint step ≤ {seed_step_max:.2f}°.
Command: `marcha optimize --params F` with F holding the planned-acceleration set and `[ga] seed = N`.
""", _opt, slow=True),
    Region("docs/firmware.md", "sag-slice", "{sag_instr:,} instructions, {sag_ms:.2f} ms on the flash model "
           "(`make bench-m4`, the 2 ms budget of a slice)",
           lambda: {"sag_instr": doc_measured.bench()["sag_slice"], "sag_ms": doc_measured.bench()["sag_slice_cycles"] / 72e6 * 1e3},
           measured=True, source="make bench-m4"),
    Region("docs/optimizer.md", "correct-cost", "worst of {win_n} windows {win_cm_s:.3f} s of 0.5 s by the flash model "
           "({win_s:.3f} s at CPI 1.25, {win_pess_s:.3f} s at the pessimistic end), longest slice {slice_cm_ms:.2f} ms\n"
           "of 2 ms, the whole image's RAM {ram_total:,} B of the {ram_budget:,} B line (75 % of 64 KB), the default configuration's fitness\n"
           "{fitness_default:,} instructions of 3,000 (`make bench-m4`)", _bench, measured=True, source="make bench-m4"),
    Region("docs/optimizer.md", "atan2-cost", "{atan2_fx} by `make bench-m4`", _bench, measured=True,
           source="make bench-m4"),
    # ---------------------------------------------------------------- docs/model.md
    Region("docs/model.md", "model-accuracy", "`make bench-m4` over the {n_pose} poses: max {acc_pose:.1f} µm",
           lambda: {**doc_measured.bench_figures(), "acc_pose": max(doc_measured.bench()["accuracy_pose_um"].values())},
           measured=True, source="make bench-m4"),
    Region("docs/model.md", "model-mass", "{mass:.1f} g in total", doc_sources.model_figures),
    Region("docs/model.md", "model-zero-pose", """
| check | Python | C |
|---|---|---|
| zero-pose sole points ({sx:.2f}, ∓{sy:.2f}, {sz:.2f}) mm | `test_model.py` | `test_robot_model.c` |
| zero-pose joint axes (q1 along x through (0, {a1y:.2f}, 0); q2, q3, q4 along −y at z = {a2z:.2f}, ({a3x:.2f}, {a3y:.2f}, {a3z:.2f}), z = {a4z:.2f}; q5 along x) | ✓ | ✓ |
| left(−q) = mirror(right(q)) for the sole and every link centre | 1e-9 mm, 200 random poses | 2 µm, 50 poses |
| total mass {mass:.1f} g; zero-pose CoM ({cx:.2f}, 0, {cz:.2f}) mm; torso, thigh and foot centres | ✓ | ✓ |
""", doc_sources.model_figures),
    # ---------------------------------------------------------------- docs/gait.md
    Region("docs/gait.md", "cart-baseline-short", "{c_mean:.2f} mm mean, {c_in:.0f} % inside", doc_sources.gait_baselines),
    Region("docs/gait.md", "spec-baseline", "\n| | ZMP error mean | max | inside the support polygon |\n|---|---|---|---|\n"
           "| **the spec's walk** (Hc 212, Fc 30, Dcp −8, Ec 0, T 1 s, Tsd 0.3 s, the ZMP at the footprint's centre) | **{s_mean:.2f} mm** | **{s_max:.2f} mm** | "
           "**{s_in:.1f} %** |\n", doc_sources.gait_baselines),
    Region("docs/gait.md", "spec-baseline-why", "{s_hipzmp:.1f} mm worst for the hip taken as the CoM, and\n"
           "the unoptimized pose's ZMP error is {s_mean:.2f} mm mean ({s_max:.2f} max, "
           "{s_in:.1f} % inside)", doc_sources.gait_baselines),
    Region("docs/gait.md", "com-behind", "the pose's CoM is {com_behind:.2f} mm\nbehind the hip on average",
           doc_sources.gait_baselines),
    Region("docs/gait.md", "cart-baseline", """
| | ZMP error mean | max | inside the support polygon |
|---|---|---|---|
| hip_mode 0 (the spec's hip), the spec's walk (50 samples per step, Ep 20 mm, Zy = Zx = 0) | {s_mean:.2f} mm | {s_max:.2f} mm | {s_in:.1f} % |
| hip_mode 1, Dcp {dcp:g} mm (the default) | {c_mean:.2f} mm | {c_max:.2f} mm | {c_in:.1f} % |
| hip_mode 1, Dcp +1.4 mm | {c14_mean:.2f} mm | {c14_max:.2f} mm | {c14_in:.1f} % |
""", doc_sources.gait_baselines),
    Region("docs/gait.md", "gait-grid", "the defaults give\n{cycle} samples per gait cycle of two steps, dt = {dt_ms:g} ms",
           doc_sources.gait_figures),
    Region("docs/gait.md", "gait-reach", """the distance
from the hip pitch axis ({drop:.2f} mm below the hip, {half:.2f} mm sideways) to the ankle pitch axis
({ankle:.2f} mm above the sole) is between `reach_min` = {rmin:.3f} mm (knee at its flexion limit) and
`reach_max` = {rmax:.3f} mm (the knee's reach peak). With the worst forward offset
`dx = max(|Dcp|, |Dcp + Lp/2|)` and sideways offset `dy = max(|Lcp − {half:.2f}|, |Lcp − Fc − {half:.2f}|)`:
`reach_min + {legs:.2f} − min(Ec, 0) ≤ Hc ≤ isqrt(reach_max² − dx² − dy²) + {legs:.2f} − max(Ec, 0)` and
`Ep ≤ Hc + min(Ec, 0) − {legs:.2f} − reach_min`. For the defaults Hc may be {hc_lo:.1f}..{hc_hi:.1f} mm and Ep
up to {ep_hi:.1f} mm""", doc_sources.gait_figures),
    Region("docs/gait.md", "joint-map", """
| joint | scale | offset (deg) | robot range over the default walk (right leg, deg) |
|---|---|---|---|
| q1 hip roll | {s1:.3f} | {o1:.3f} | {lo1:.1f} .. {hi1:.1f} |
| q2 hip pitch | {s2:.3f} | {o2:.3f} | {lo2:.1f} .. {hi2:.1f} |
| q3 knee | {s3:.3f} | {o3:.3f} | {lo3:.1f} .. {hi3:.1f} (knee flexed {nhi3:.0f}..{nlo3:.0f}°) |
| q4 ankle pitch | {s4:.3f} | {o4:.3f} | {lo4:.1f} .. {hi4:.1f} |

The pose it gives: a crouched walk with bent knees, the sole within {flat:.1f}° of flat (q2 + q3 + q4),
all joints within the limits of `robot.toml`.
""", lambda: {**doc_sources.gait_figures(), "nhi3": -doc_sources.gait_figures()["hi3"],
              "nlo3": -doc_sources.gait_figures()["lo3"]}),
    Region("docs/gait.md", "ct-kernels", """the defaults (dt {k_dt:g} ms, Zc {Zc:g} mm) r = {k_r:.4f}, K = {k_K}; dt {k50_dt:g} ms: {k50_r:.4f}, {k50_K}; dt {k100_dt:g} ms: {k100_r:.4f}, {k100_K};
dt {k40_dt:g} ms, Zc 120 mm: {k40_r:.4f}, {k40_K}; dt {kmin_dt:g} ms, Zc 100 mm: {kmin_r:.4f}, {kmin_K} (the cap is reached only below dt ≈ 2 ms).
With the spec's straight ZMP ramps the walk would start on the reference but not at rest (the
defaults' hip velocity at sample 0: x {v0x:.0f} mm/s, y {v0y:.0f} mm/s)""", doc_sources.gait_figures),
    Region("docs/gait.md", "rest-shift", """The defaults: α = ({ax:.2f}, {ay:.2f}) mm at the start, the mirror image at the end; the ZMP reference
reaches y = {zpeak:.1f} mm before it goes to the right foot's point ({zfoot:.1f} mm); the hip's speed at both
ends is {vend:.4f} mm/s, its acceleration 0; the baseline is {b_mean:.2f} mm mean, {b_max:.2f} max, {b_in:.0f} % inside""",
           doc_sources.gait_figures),
    # ---------------------------------------------------------------- docs/performance.md
    Region("docs/performance.md", "native-cases", "({n_checked:,}\ncases)", _bench, measured=True, source="make bench-m4"),
    Region("docs/performance.md", "effective-cpi", "CPI of {cpi_planner_min:.2f}-{cpi_planner_max:.2f} on the planner code, {cpi_fourier:.2f} on the smoothing",
           _bench, measured=True, source="make bench-m4"),
    Region("docs/performance.md", "inputs", "(`GAIT_PARAMS_DEFAULT_INIT`, {n_gait} samples) and over the {n_pose} model poses", _bench,
           measured=True, source="make bench-m4"),
    Region("docs/performance.md", "cases", """
| case (worst over the inputs) | instructions | 72 MHz, CPI 1.25 | flash model |
|---|---:|---:|---:|
| `model_pose` (both legs, 11 centres, CoM) | {pose:,} | {pose_us:.1f} us | {pose_cm_us:.1f} us |
| `model_pose_leg` (one leg + CoM: a mutation touching one leg) | {pose_leg_instr:,} | {pose_leg_instr_us:.1f} us | |
| `model_pose_translate` (hip genes only) | {pose_translate_instr:,} | {pose_translate_instr_us:.1f} us | |
| fitness stand-in (pose + ZMP + 2 sole distances + ZMP distance) | {standin:,} | {standin_us:.1f} us | {standin_cm_us:.1f} us |
| **`ga_fitness`, joint genes** (the stand-in's terms + sole tilt) | **{fitness:,}** | {fitness_us:.1f} us | {fitness_cm_us:.1f} us |
| **`ga_fitness`, IK mode** (+ 2 x `ga_leg_ik`), worst of {n_ik_level} level-leg inputs ({fitness_ik_level:,}) and {n_ik_clamped} clamped-leg inputs ({fitness_ik_clamped:,}; {n_ik_legs_clamped} legs at a joint limit) | **{fitness_ik:,}** | {fitness_ik_us:.1f} us | {fitness_ik_cm_us:.1f} us |
| `ga_atan2_bam` (= `fx_atan2_bam`, the IK's atan2), per call | {atan2_ga:,} | | |
| GA instant, joint genes (pop 12, 12 generations, no early stop; {ga_instant_evals} evaluations) | {ga_instant:,} | {ga_instant_ms:.2f} ms | {ga_instant_cm_ms:.2f} ms |
| GA instant, IK mode ({ga_instant_ik_evals} evaluations) | {ga_instant_ik:,} | {ga_instant_ik_ms:.2f} ms | {ga_instant_ik_cm_ms:.2f} ms |
| **replan one step, joint genes** (50 instants, all unstable; {replan_step_evals:,} evaluations) | {replan_step:,} | **{replan_step_s:.3f} s** | **{replan_step_cm_s:.3f} s** |
| **replan one step, IK mode** ({replan_step_ik_evals:,} evaluations) | {replan_step_ik:,} | **{replan_step_ik_s:.3f} s** | **{replan_step_ik_cm_s:.3f} s** |
| Fourier smoothing (8 joint trajectories x 100 samples, 10 harmonics) | {fourier:,} | {fourier_ms:.1f} ms | {fourier_cm_ms:.1f} ms |
| servo tick encoding (joint map + SYNC_WRITE of 10 goals, 38 bytes) | {servo_tick:,} | {servo_tick_us:.1f} us | {servo_tick_cm_us:.1f} us |
""", _bench, measured=True, source="make bench-m4"),
    Region("docs/performance.md", "walks", """
| the firmware on the chip | the defaults | full search (the gate failing at every instant) | the closed loop (sensors, balance at every tick) |
|---|---:|---:|---:|
| windows (steps planned), worst | {d_win_n}, window {d_win_worst} ({d_win_instr:,} instructions) | {f_win_n}, window {f_win_worst} ({f_win_instr:,} instructions) | {c_win_n}, window {c_win_worst} ({c_win_instr:,} instructions) |
| worst window at CPI 1.0 (margin to 0.5 s) | {d_win_cpi1_s:.3f} s ({d_win_cpi1_margin:+.0f} %) | {f_win_cpi1_s:.3f} s ({f_win_cpi1_margin:+.0f} %) | {c_win_cpi1_s:.3f} s ({c_win_cpi1_margin:+.0f} %) |
| at CPI 1.25 | {d_win_cpi125_s:.3f} s ({d_win_cpi125_margin:+.0f} %) | {f_win_cpi125_s:.3f} s ({f_win_cpi125_margin:+.0f} %) | {c_win_cpi125_s:.3f} s ({c_win_cpi125_margin:+.0f} %) |
| **by the flash model** | **{d_win_flash_s:.3f} s ({d_win_flash_margin:+.0f} %)** | **{f_win_flash_s:.3f} s ({f_win_flash_margin:+.0f} %)** | **{c_win_flash_s:.3f} s ({c_win_flash_margin:+.0f} %)** |
| at the pessimistic end | {d_win_pess_s:.3f} s ({d_win_pess_margin:+.0f} %) | {f_win_pess_s:.3f} s ({f_win_pess_margin:+.0f} %) | {c_win_pess_s:.3f} s ({c_win_pess_margin:+.0f} %) |
| worst slice at CPI 1.0 / 1.25 (margin to 2 ms) | {d_slice_cpi1_ms:.2f} / {d_slice_cpi125_ms:.2f} ms ({d_slice_cpi125_margin:+.0f} %) | {f_slice_cpi1_ms:.2f} / {f_slice_cpi125_ms:.2f} ms ({f_slice_cpi125_margin:+.0f} %) | {c_slice_cpi1_ms:.2f} / {c_slice_cpi125_ms:.2f} ms ({c_slice_cpi125_margin:+.0f} %) |
| **worst slice by the flash model** | **{d_slice_flash_ms:.2f} ms ({d_slice_flash_margin:+.0f} %)**: {d_slice_at} | **{f_slice_flash_ms:.2f} ms ({f_slice_flash_margin:+.0f} %)**: {f_slice_at} | **{c_slice_flash_ms:.2f} ms ({c_slice_flash_margin:+.0f} %)**: {c_slice_at} |
| worst slice at the pessimistic end | {d_slice_pess_ms:.2f} ms ({d_slice_pess_margin:+.0f} %) | {f_slice_pess_ms:.2f} ms ({f_slice_pess_margin:+.0f} %) | {c_slice_pess_ms:.2f} ms ({c_slice_pess_margin:+.0f} %) |
| servo tick (lib/app's: interpolation, sag feedback, bus, LOG), worst / median, flash model | {d_tick_instr:,} instructions, {d_tick_flash_ms:.2f} / {d_tick_median_ms:.2f} ms | {f_tick_instr:,} instructions, {f_tick_flash_ms:.2f} / {f_tick_median_ms:.2f} ms | {c_tick_instr:,} instructions, {c_tick_flash_ms:.2f} / {c_tick_median_ms:.2f} ms |
| LOG records: optimized, degraded, late | {d_logs} records: {d_optimized_logs}, {d_degraded_logs}, {d_late_logs} | {f_logs} records: {f_optimized_logs}, {f_degraded_logs}, {f_late_logs} | {c_logs} records: {c_optimized_logs}, {c_degraded_logs}, {c_late_logs} |
| longest poll with a host command (flash model) | {d_cmd_flash_ms:.2f} ms: {d_cmd_at} | {f_cmd_flash_ms:.2f} ms: {f_cmd_at} | {c_cmd_flash_ms:.2f} ms: {c_cmd_at} |
| servo tick, CPU (flash model) + bus time, worst (margin to 8 ms: the tick less a slice) | {d_tick_total_ms:.2f} ms ({d_tick_bus_us} us bus) | {f_tick_total_ms:.2f} ms ({f_tick_bus_us} us bus) | {c_tick_total_ms:.2f} ms ({c_tick_bus_us} us bus) |
| what the closed loop adds to the servo tick: the worst tick over the defaults' worst (the median's growth); of it, its own code (sensors' drivers, estimator, balance, fall check, leg IK; the rest is the 64-bit divisions and the model's pose it calls), worst, CPI 1.25 / flash model | | | +{c_tick_growth_instr:,} instructions, +{c_tick_growth_flash_ms:.2f} ms by the flash model (median +{c_tick_growth_median_ms:.2f} ms); own code {c_closed_instr:,} instructions, {c_closed_cpi125_ms:.2f} / {c_closed_flash_ms:.2f} ms; the balance layer correcting in {c_balance_ticks} of {c_walk_ticks} walking ticks |
| TICK_LATE, PLAN_LATE events; ticks at most ... behind | {d_tick_late}, {d_plan_late}; {d_behind_us} us | {f_tick_late}, {f_plan_late}; {f_behind_us} us | {c_tick_late}, {c_plan_late}; {c_behind_us} us |
| deepest stack (painted, fw_init and every fw_poll) | {d_stack:,} B | {f_stack:,} B | {c_stack:,} B |
""", _bench, measured=True, source="make bench-m4"),
    Region("docs/performance.md", "budgets", """
| budget | measured | verdict |
|---|---|---|
| <= 3,000 instructions per fitness evaluation | joint genes {fitness:,}; IK mode, rate limit off {fitness_ik:,} (level legs {fitness_ik_level:,}, clamped legs {fitness_ik_clamped:,}); the default configuration (IK, the CoM-tracking fitness with `w_acc` 0, joint-rate limit on with a previous instant; {n_default} inputs, {n_default_tilted} with a tilted sole, {n_default_clamped} with a leg at a joint limit) {fitness_default:,} | {v_fit} |
| <= 3,000 instructions per fitness evaluation, the CoM-tracking fitness with `w_acc` 5 (**not shipped**: the defaults' `w_acc` is 0; the default configuration's {n_default} inputs) | {fitness_com:,} (mean {fitness_com_mean:,.0f}) | {v_fit_com}, not shipped (no effect on the exit status) |
| replanning of one step (50 instants, gate and early stop off) within 0.5 s | joint genes {replan_step_s:.3f} s at CPI 1.25, {replan_step_cm_s:.3f} s by the flash model, {replan_step_pess_s:.3f} s at the pessimistic end; IK mode {replan_step_ik_s:.3f} / {replan_step_ik_cm_s:.3f} / {replan_step_ik_pess_s:.3f} s | {v_step} on the flash model |
| the firmware's planner window, the defaults, within 50 % of its step | worst of {d_win_n} windows: {d_win_cpi125_s:.3f} s at CPI 1.25, {d_win_flash_s:.3f} s by the flash model | {d_win_ok} |
| the firmware's planner window, full search, within 50 % of its step | worst of {f_win_n} windows: {f_win_cpi125_s:.3f} s at CPI 1.25, {f_win_flash_s:.3f} s by the flash model | {f_win_ok} |
| the firmware's planner window, the closed loop, within 50 % of its step | worst of {c_win_n} windows: {c_win_cpi125_s:.3f} s at CPI 1.25, {c_win_flash_s:.3f} s by the flash model | {c_win_ok} |
| every planner slice <= 2 ms | the defaults {d_slice_flash_ms:.2f} ms, full search {f_slice_flash_ms:.2f} ms, the closed loop {c_slice_flash_ms:.2f} ms by the flash model | {d_slice_ok}, {f_slice_ok}, {c_slice_ok} |
| a servo tick's CPU (flash model) and bus time <= 8 ms (the 10 ms tick less a slice) | the defaults {d_tick_total_ms:.2f} ms, full search {f_tick_total_ms:.2f} ms, the closed loop {c_tick_total_ms:.2f} ms (its CPU {c_tick_cpi125_ms:.2f} ms at CPI 1.25, {c_tick_flash_ms:.2f} ms by the flash model) | {d_tick_ok}, {f_tick_ok}, {c_tick_ok} |
| the walk on the chip: no tick a whole tick late, no plan late | the defaults {d_tick_late} / {d_plan_late}; full search {f_tick_late} / {f_plan_late}, {f_degraded_logs} of {f_logs} instants degraded; the closed loop {c_tick_late} / {c_plan_late} | {d_late_ok}, {f_late_ok}, {c_late_ok} |
| the whole image's RAM <= 75 % of 64 KB ({ram_budget:,} B) | statics {ram_statics:,} B + stack {ram_stack:,} B + interrupt frames {ram_irq:,} B = {ram_total:,} B ({ram_pct:.0f} % of 64 KB) | {ram_ok} |
| accuracy vs the double model <= 0.1 mm on soles, CoM, ZMP | default gait ({n_gait} samples) and {n_pose} model poses: worst {acc_sole:.1f} um sole, {acc_com:.1f} um CoM, {acc_zmp:.1f} um ZMP | {v_acc} |

`make bench-m4`: {shipped_ok}.
""", _bench, measured=True, source="make bench-m4"),
    Region("docs/performance.md", "memory", """
| group | flash (B) |
|---|---:|
| lib/fixmath (sine and atan tables, 4,100 B each) | {flash_fixmath:,} |
| lib/app | {flash_app:,} |
| lib/gait_optimizer | {flash_gaopt:,} |
| lib/dynamixel | {flash_dxl:,} |
| lib/gait (incl. the human joint table) | {flash_gait:,} |
| lib/robot_model | {flash_model:,} |
| lib/gait_params, lib/host_link, lib/param_store | {flash_params_link_store:,} |
| libgcc (64-bit division) + newlib-nano | {flash_libc:,} |
| firmware/marcha_fw.c | {flash_fw:,} |
| **firmware's portable core, total** | **{fw_flash:,}** |
| harness (test vectors, step buffers, the simulated servos; bench only) | {flash_harness:,} |

| RAM of the whole image | bytes | from |
|---|---:|---|
| the portable core's statics (`firmware/marcha_fw.c`: `app`, `planner`, `bus`, the USB ring; lib/gait's cart-table memo {ram_gait_memo:,} B) | {ram_portable:,} | the bench link map |
| the Arduino glue's statics (`firmware/main.cpp`: the board table, the Teensy bus port and the sensors' ports) | {ram_glue:,} | their sizes in the bench image |
| the Teensy core (USB buffers and descriptors, Serial1's buffers) | {ram_core:,} | the real `pio run -e teensy31` link (platform teensy 5.2.0, core 1.62), a stated constant |
| the Wire library (`Wire`, `Wire1`: 188 B each) | {ram_wire:,} | its source compiled for the MK20DX256, a stated constant |
| newlib (the C library the core links) | {ram_newlib:,} | the same link, a stated constant |
| the stack: the deepest painted path ({ram_stack_painted:,} B over `fw_init` and every `fw_poll` of the three walks) + the core's `main`/`loop` frames ({ram_core_frames} B, taken) | {ram_stack:,} | the firmware on the chip |
| interrupt frames: {ram_irq_levels} nested levels (USB, Serial1, SysTick) x (36 B exception frame + 96 B handler, taken) | {ram_irq:,} | the Teensy core's priorities |
| **total** | **{ram_total:,}** | of {ram_budget:,} B (75 % of 64 KB): {ram_ok} |

The static call-graph bound of the firmware's stack, every function-pointer call resolved to any
address-taken function, is {ram_stack_bound:,} B (it strings together ports that never call each other);
with it in place of the painted path the total would be {ram_bound_total:,} B.
""", _bench, measured=True, source="make bench-m4"),
    # ---------------------------------------------------------------- docs/search.md
    Region("docs/search.md", "chip-time", """{eval_us:.0f} us a fitness
   evaluation, {instant_ms:.2f} ms the rest of an instant (its gait sampling and GA set-up), {slice_ms:.2f} ms a smoothing
   or CoM/ZMP slice, with `[app] sag_ff` > 0 {sag_ms:.2f} ms a sag slice of {sag_batch} instants, and with `[ga] correct`
   the correction's IK poses and multi-body ZMPs (each iteration's sample range and a neighbour each
   side, `marcha.optimize.consistent.window_ranges`), with `[ga] fitness 1` one more pose an
   instant (its CoM target), at {pose_ms:.2f} ms a pose""", doc_sources.chip_time_figures),
    Region("docs/performance.md", "default-evals", "The default GA does far less on the default gait: {cur_evals_mean:.1f} evaluations per\n"
           "instant mean, {cur_evals_max} max (`marcha optimize`)", _cur),
]
