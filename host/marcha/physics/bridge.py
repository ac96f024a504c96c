"""The physics side of the SITL's lockstep interface, version 2 (docs/physics.md, "Lockstep interface").

`marcha_sitl --physics "python -m marcha.physics.bridge"` starts this server as a child process: its
stdin carries the SITL's handshake line and command frames, its stdout the answers. Each command
frame holds the registers the ten simulated AX-18As hold at the frame's time and the configuration
registers the firmware wrote into the SITL's simulated MPU-6050 (with the ADC's settings); the server
puts them on the physics world (marcha.physics.world.World) and its sensors (marcha.physics.sensors),
steps it by one lockstep step (1 ms) and answers the sensed state per servo, the torso's pose, the
IMU's data registers and the soles' ADC counts, and a truth block for tests and tools. Any simulator
that speaks the same frames can stand in for this one; marcha.physics.lockstep is the interface's
codec (firmware/sitl/lockstep.h is the SITL's copy).

    python -m marcha.physics.bridge [--slope-factor F] [--friction MU] [--seed N] [--trace FILE]
                                    [--trace-every-ms N] [--goals FILE] [--sensors FILE] [--no-stand]
                                    [world options] [--push DV,DIR,PHASE[,STEP]]
                                    [--params FILE] [--steps K] [--record FILE.npz] [--stop-on-fall]

World options (marcha.physics.variant.Variant, marcha.physics.disturb): --link-mass-scale,
--torso-mass-scale, --latency-ms, --rotor-inertia-scale, --slope-deg (uphill along +x; negative:
downhill), --cross-slope-deg (the floor rising towards +y), --bumps-mm, --bumps-seed and --bumps-shape. --push
applies a push at a phase of a step of the walk, timed from the walk's start (the first goal change
after the stand's release) by the gait parameters of --params (default: the defaults) with [gait]
k = --steps; --params also places the robot with its soles at the plan's starting footprints (as
does an uneven floor, its soles centred on the origin). --record writes the walk's record
(marcha.physics.recorder) when the SITL ends, or at a fall with --stop-on-fall.

--seed chooses the sensors' parts and noise (the same seed, the same readings); --sensors writes a
CSV of the sensor block, the truth block and the configuration every --trace-every-ms.
"""
from __future__ import annotations

import argparse
import math
import sys
from typing import BinaryIO, Callable, Sequence

from marcha.physics.lockstep import (ADC_CHANNELS, FLAG_LEFT_LOADED, FLAG_RIGHT_LOADED, I_GOAL, I_LIMIT, I_MARGIN,
                                    I_PUNCH, I_SLOPE, I_SPEED, I_TORQUE, IMU_PRESENT, NAME, REG_INDEX, SENSOR_FIELDS,
                                    STATE_FIELDS, TRUTH_FIELDS, VERSION, LockstepError, _check_header, _cmd_rows,
                                    _cmd_sensors, cmd_size, encode_command, encode_state_columns, handshake_line,
                                    parse_handshake, truth_values)

# ---------------------------------------------------------------- the server
SETTLE_FRAMES = 20     # the stand releases the robot after this many frames of steady goals with torque on


def world_body(world) -> tuple[float, ...] | None:
    """Torso x, y, z (m) and roll, pitch, yaw (rad) of a world that offers torso_pose() (World: a
    position in mm and the angles in rad), else None."""
    fn = getattr(world, "torso_pose", None)
    if not callable(fn):
        return None
    pos_mm, rpy = fn()
    return (*(float(v) / 1000.0 for v in pos_mm), *(float(a) for a in rpy))


def world_columns(world, n: int) -> list[list[int]]:
    """Every servo's state as columns in STATE_FIELDS order; one vectorised pass on a World (its
    servo bank: the same figures as World.servo_state(j), which recomputes all ten for each j),
    else servo_state(j) for each servo."""
    sv = getattr(world, "servos", None)
    if n == 10 and all(hasattr(sv, f) for f in ("positions", "present_speed_raw", "present_load_raw")) \
            and hasattr(world, "servo_angles") and hasattr(world, "servo_torques"):
        om = world.dir * world.data.qvel[world._v0:world._v0 + n]
        return [[int(v) for v in sv.positions(world.servo_angles()).tolist()],
                [int(v) for v in sv.present_speed_raw(om).tolist()],
                [int(v) for v in sv.present_load_raw(world.servo_torques()).tolist()],
                [int(round(world.servo_params.supply_v * 10))] * n, [int(round(world.servo_params.temperature_c))] * n]
    st = [world.servo_state(j) for j in range(n)]
    return [[int(s[f]) for s in st] for f in STATE_FIELDS]


def world_states(world, n: int) -> list[dict]:
    """Every servo's state as World.servo_state(j) gives it (see world_columns)."""
    cols = world_columns(world, n)
    return [dict(zip(STATE_FIELDS, (c[j] for c in cols))) for j in range(n)]


def goal_pose(world, goals: Sequence[int]):
    """Joint angles (rad) of the servos' goal positions on a World, clipped into the joint limits."""
    import numpy as np
    from marcha.physics import model as pmodel
    from marcha.physics.servo import CENTRE, UNITS_PER_DEG
    ang = np.radians((np.asarray(goals, dtype=float) - CENTRE) / UNITS_PER_DEG)
    q = (ang - world.zero_rad) / world.dir
    for side in (0, 1):
        lo, hi = pmodel.joint_limits_rad(side, world.robot)
        q[5 * side:5 * side + 5] = np.clip(q[5 * side:5 * side + 5], lo, hi)
    return q


def place_standing(world, q) -> None:
    """World.reset_standing(q), then lifted so that no contact penetrates the floor: reset_standing
    puts the lower sole *point* on the floor, so a sole that is not level (a stand pose whose ankle
    does not cancel the hip roll, as the firmware's may be after rounding to servo units) would
    start with an edge inside the floor and be thrown up by the contact."""
    world.reset_standing(q)
    m, d, mj = world.model, world.data, world._mj
    dist = [d.contact[i].dist for i in range(d.ncon)]
    if dist and min(dist) < 0.0:
        d.qpos[2] -= min(dist)
        if callable(getattr(world, "forward", None)):
            world.forward()          # the contacts and sensors of the placed state
        else:
            mj.mj_forward(m, d)


def serve(make_world: Callable[[], object], rfile: BinaryIO, wfile: BinaryIO, name: str = "marcha.physics",
          trace: BinaryIO | None = None, trace_every: int = 10, log=sys.stderr, stand: bool = True,
          goals_trace: BinaryIO | None = None, recorder=None, seed: int = 1,
          sensors_trace: BinaryIO | None = None) -> int:
    """Answer one SITL until it closes the pipe. Returns the exit code: 0 at a clean end, 2 for a
    refused handshake, 3 for a bad frame (the reason goes to log).

    stand (a World, i.e. one with reset_standing): the robot starts on a stand, as a real one is
    held while its servos are limp: until every servo has had torque on with unchanged goals for
    SETTLE_FRAMES frames, the world is not stepped and the robot is placed standing at the goal
    pose each frame (time still advances); then it is released and the physics runs.

    goals_trace: a CSV of every servo's registers at each frame where one of them changed (the goals
    the SITL sent, in AX units, firmware joint order, with torque, slope, margin, punch, moving speed
    and torque limit; CW = CCW as the firmware writes them; marcha.physics.compare reads it).

    recorder: a marcha.physics.recorder.WalkRecorder (the walk's start, its push, its record); its
    after_step returning False ends the serving (exit code 0) after the frame's answer.

    seed: the sensors' parts and noise (marcha.physics.sensors; a World only). sensors_trace: a CSV
    every trace_every frames of the sensor block as sent (the IMU's data registers, the ADC counts),
    the truth block and the configuration the command carried."""
    line = rfile.readline(256)
    try:
        n, step_us = parse_handshake(line)
    except LockstepError as e:
        wfile.write(f"{NAME} {VERSION} error {e.reason}\n".encode())
        wfile.flush()
        print(f"bridge: handshake refused: {e.reason}", file=log)
        return 2
    world = make_world()
    ts = float(getattr(world, "timestep_s", 0.001))
    sub = round(step_us * 1e-6 / ts)
    if sub < 1 or abs(sub * ts - step_us * 1e-6) > 1e-9:
        wfile.write(f"{NAME} {VERSION} error step_us={step_us} is not a multiple of the world's "
                    f"{ts * 1e6:g} us step\n".encode())
        wfile.flush()
        return 2
    sensors = None
    if callable(getattr(world, "sensor", None)):
        from marcha.physics.sensors import WorldSensors
        sensors = WorldSensors(world, seed=seed)
    wfile.write(f"{NAME} {VERSION} ok {name} servos={n} step_us={step_us} seed={seed}\n".encode())
    wfile.flush()
    held: list[dict] = [{} for _ in range(n)]      # registers last given to the world, per servo
    size = cmd_size(n)
    frame = 0
    on_stand = stand and callable(getattr(world, "reset_standing", None))
    steady, last_goals = 0, None
    if trace:
        trace.write(b"time_s,torso_x_m,torso_y_m,torso_z_m,roll_deg,pitch_deg,yaw_deg,on_stand\n")
    if goals_trace:
        goals_trace.write((",".join(["time_us", "on_stand"] + [f"goal{j}" for j in range(n)]
                                    + [f"torque{j}" for j in range(n)] + [f"slope{j}" for j in range(n)]
                                    + [f"margin{j}" for j in range(n)] + [f"punch{j}" for j in range(n)]
                                    + [f"speed{j}" for j in range(n)] + [f"limit{j}" for j in range(n)]) + "\n").encode())
    if sensors_trace:
        sensors_trace.write((",".join(["time_s", "on_stand", "ax", "ay", "az", "temp", "gx", "gy", "gz"]
                                      + [f"adc{c}" for c in range(ADC_CHANNELS)] + list(TRUTH_FIELDS)
                                      + ["right_loaded", "left_loaded"] + list(SENSOR_FIELDS)) + "\n").encode())
    last_rows = None
    last_sn = None
    while True:
        buf = rfile.read(size)
        if not buf:
            return 0
        try:
            if len(buf) < size:
                raise LockstepError(f"short command frame: {len(buf)} of {size} bytes before the end of input")
            _check_header(buf, n, step_us, frame)
            rows = _cmd_rows(buf, n)
            sn = _cmd_sensors(buf, n)
        except LockstepError as e:
            print(f"bridge: frame {frame}: {e.reason}", file=log)
            return 3
        time_us = frame * step_us
        if goals_trace and rows != last_rows:
            cols = [r[I_GOAL] for r in rows] + [r[I_TORQUE] for r in rows] + [r[I_SLOPE] for r in rows] \
                + [r[I_MARGIN] for r in rows] + [r[I_PUNCH] for r in rows] + [r[I_SPEED] for r in rows] \
                + [r[I_LIMIT] for r in rows]
            goals_trace.write((",".join(str(v) for v in [time_us, int(on_stand)] + cols) + "\n").encode())
            last_rows = rows
        if on_stand:
            goals = [r[I_GOAL] for r in rows]
            powered = all(r[I_TORQUE] and r[I_LIMIT] for r in rows)
            if goals != last_goals:
                place_standing(world, goal_pose(world, goals))
                held = [dict(h, torque_enable=None, goal=None) for h in held]   # reset_standing set these
            steady = steady + 1 if powered and goals == last_goals else 0
            last_goals = goals
            if steady >= SETTLE_FRAMES:
                on_stand = False
        for j, r in enumerate(rows):
            h = held[j]
            if h.get("row") == r:
                continue
            for reg, i in REG_INDEX:
                if h.get(reg) != r[i]:
                    world.set_register(j, reg, r[i])
                    h[reg] = r[i]
            if h.get("goal") != r[I_GOAL]:
                world.set_goal(j, r[I_GOAL])
                h["goal"] = r[I_GOAL]
            h["row"] = r
        if recorder is not None:
            recorder.before_step(world, frame, [r[I_GOAL] for r in rows], on_stand, step_us)
        if sensors is not None and sn != last_sn:
            from marcha.physics.imu import ImuConfig
            sensors.configure(ImuConfig(sn["pwr_mgmt_1"], sn["smplrt_div"], sn["config"], sn["gyro_config"],
                                        sn["accel_config"], bool(sn["imu_flags"] & IMU_PRESENT)),
                              sn["adc_bits"], sn["adc_averaging"])
            last_sn = sn
        if sensors is None:
            if not on_stand:
                world.step(sub)
            imu = adc = truth = None
        else:
            for _ in range(sub):
                if not on_stand:
                    world.step(1)
                sensors.step(held=on_stand)
            imu, adc, truth = sensors.registers(), sensors.counts(), sensors.truth(held=on_stand)
        body = world_body(world)
        out = encode_state_columns(frame, time_us + step_us, world_columns(world, n), body, imu, adc, truth,
                                   sn["adc_bits"])
        wfile.write(out)
        wfile.flush()
        if recorder is not None and not recorder.after_step(world, frame, on_stand):
            return 0
        if trace and body is not None and (frame + 1) % trace_every == 0:
            x, y, z, r, p, yw = body
            trace.write(f"{(time_us + step_us) / 1e6:.3f},{x:.6f},{y:.6f},{z:.6f},{math.degrees(r):.4f},"
                        f"{math.degrees(p):.4f},{math.degrees(yw):.4f},{int(on_stand)}\n".encode())
        if sensors_trace and (frame + 1) % trace_every == 0:
            tv, tf = truth_values(truth) if truth is not None else ([0] * 15, 0)
            row = [f"{(time_us + step_us) / 1e6:.3f}", int(on_stand), *(imu or [0] * 7), *(adc or [0] * 8), *tv,
                   int(bool(tf & FLAG_RIGHT_LOADED)), int(bool(tf & FLAG_LEFT_LOADED)), *(sn[f] for f in SENSOR_FIELDS)]
            sensors_trace.write((",".join(str(v) for v in row) + "\n").encode())
        frame += 1


def bench(frames: int, echo=print) -> float:
    """The bridge's own cost per lockstep frame (decode, registers, one 1 ms World step, the sensor
    models, servo states, torso pose, truth, encode), in-process on frames of a standing robot (on the
    stand for its first 20 frames, then free); returns CPU us per frame (process time: what one core
    spends, whatever else the machine runs)."""
    import io
    import time
    from marcha.physics.world import World
    goal = [512, 600, 350, 590, 512, 512, 424, 674, 434, 512]
    row = dict(torque_enable=1, moving_speed=0, torque_limit=1023, punch=32, cw_compliance_margin=1,
               ccw_compliance_margin=1, cw_compliance_slope=32, ccw_compliance_slope=32)
    from marcha.model.sensors import IMU, SOLES
    sn = {"pwr_mgmt_1": IMU.pwr_mgmt_1, "smplrt_div": IMU.smplrt_div, "config": IMU.config,
          "gyro_config": IMU.gyro_config, "accel_config": IMU.accel_config, "imu_flags": IMU_PRESENT,
          "adc_bits": SOLES.adc_bits, "adc_averaging": SOLES.adc_averaging}
    inp = io.BytesIO(handshake_line(10, 1000) + b"".join(
        encode_command(i, i * 1000, 1000, [dict(row, id=9 + j, goal=goal[j]) for j in range(10)], sn)
        for i in range(frames)))
    world = World()
    t0, c0 = time.perf_counter(), time.process_time()
    code = serve(lambda: world, inp, io.BytesIO())
    wall = (time.perf_counter() - t0) / frames * 1e6
    us = (time.process_time() - c0) / frames * 1e6
    if code:
        raise RuntimeError(f"bridge bench: serve returned {code}")
    echo(f"lockstep bridge: {frames} frames of 1 ms, {us:.0f} us CPU per frame: {1000.0 / us:.1f}x real time on "
         f"one core ({wall:.0f} us wall per frame; the bridge alone, the SITL and the pipe add to it)")
    return us


def parser() -> argparse.ArgumentParser:
    """The bridge's command line."""
    ap = argparse.ArgumentParser(prog="python -m marcha.physics.bridge", description=__doc__.split("\n\n")[0])
    ap.add_argument("--slope-factor", type=float, default=1.0,
                    help="compliance slope x factor (2: servos half as stiff; marcha.physics.variant.Variant)")
    ap.add_argument("--friction", type=float, default=None, help="sole-floor friction (default robot.toml's)")
    ap.add_argument("--trace", default=None, help="CSV of the torso pose every --trace-every-ms")
    ap.add_argument("--goals", default=None, help="CSV of the servos' registers (goals, torque, slope, margin, "
                    "punch, moving speed, torque limit) at every frame where one changed: the goals the SITL sent "
                    "(marcha physics compare)")
    ap.add_argument("--trace-every-ms", type=int, default=10, help="trace period in lockstep frames (1 ms)")
    ap.add_argument("--bench", type=int, default=0, metavar="N",
                    help="no SITL: time N frames of a robot standing on the world in-process and print the cost")
    ap.add_argument("--seed", type=int, default=1,
                    help="the sensors' parts (offsets, spreads) and noise: the same seed gives the same readings")
    ap.add_argument("--sensors", default=None, help="CSV of the sensor block (IMU registers, ADC counts), the truth "
                    "block and the IMU/ADC configuration every --trace-every-ms")
    ap.add_argument("--no-stand", action="store_true",
                    help="no stand: the robot is free from frame 0 (limp until its servos get torque)")
    g = ap.add_argument_group("world (marcha.physics.variant.Variant) and disturbances (marcha.physics.disturb)")
    g.add_argument("--link-mass-scale", type=float, default=1.0, help="every leg link's mass and inertia x scale")
    g.add_argument("--torso-mass-scale", type=float, default=1.0, help="the torso's mass and inertia x scale")
    g.add_argument("--latency-ms", type=float, default=0.0, help="every goal write acts this much later")
    g.add_argument("--rotor-inertia-scale", type=float, default=1.0,
                   help="the servos' rotor inertia x scale (robot.toml [servo_model] rotor_inertia_kgm2, an assumption)")
    g.add_argument("--slope-deg", type=float, default=0.0,
                   help="floor slope along the walk: uphill (the floor rises along +x) by this; negative: downhill")
    g.add_argument("--cross-slope-deg", type=float, default=0.0,
                   help="floor slope across the walk: the floor rises towards +y (left) by this; negative: right")
    g.add_argument("--bumps-mm", type=float, default=0.0, help="an uneven floor: seeded box bumps up to this high")
    g.add_argument("--bumps-seed", type=int, default=1, help="the bumps' seed")
    g.add_argument("--bumps-shape", default="dome", help="the bumps' shape: dome (spherical caps) or box")
    g.add_argument("--push", default=None, metavar="DV,DIR,PHASE[,STEP]",
                   help="a 20 ms push on the pelvis: DV m/s of the robot's velocity, DIR +x -x +y -y or an angle (deg), "
                        "PHASE start-single mid-single end-single mid-double, STEP the step index (default k // 2); "
                        "or DV,DIR,t=SECONDS of walk time")
    g.add_argument("--params", default=None, metavar="FILE",
                   help="the parameter file the SITL walks (its gait times the push and places the robot at its "
                        "starting footprints; default: the defaults)")
    g.add_argument("--steps", type=int, default=None, help="[gait] k of the walk (default: the parameter file's)")
    g.add_argument("--record", default=None, metavar="FILE.npz",
                   help="write the walk's record (marcha.physics.recorder: 10 ms rows, the walk's start, pushes, fall)")
    g.add_argument("--stop-on-fall", action="store_true",
                   help="with --record: stop at a fall (the SITL then ends on the closed pipe)")
    return ap


def main(argv: list[str] | None = None) -> int:
    a = parser().parse_args(argv)
    if a.bench:
        bench(a.bench)
        return 0
    rfile, wfile = sys.stdin.buffer, sys.stdout.buffer
    sys.stdout = sys.stderr          # nothing but frames on the lockstep pipe
    try:
        variant, recorder, feet = _world_setup(a)
    except ValueError as e:          # refused at the handshake, so that the SITL prints the reason
        reason = " ".join(str(e).split())
        rfile.readline(256)
        wfile.write(f"{NAME} {VERSION} error {reason}\n".encode())
        wfile.flush()
        print(f"bridge: {reason}", file=sys.stderr)
        return 2

    def make_world():
        from marcha.physics.world import World
        return World(variant=variant, feet_origin_mm=feet)

    trace = open(a.trace, "wb") if a.trace else None
    goals = open(a.goals, "wb") if a.goals else None
    sens = open(a.sensors, "wb") if a.sensors else None
    try:
        return serve(make_world, rfile, wfile, trace=trace, trace_every=max(1, a.trace_every_ms), stand=not a.no_stand,
                     goals_trace=goals, recorder=recorder, seed=a.seed, sensors_trace=sens)
    finally:
        for f in (trace, goals, sens):
            if f:
                f.close()
        if recorder is not None and a.record:
            recorder.save(a.record)


def variant_options(v) -> list[str]:
    """The bridge's command-line options of a marcha.physics.variant.Variant (its push included; its
    compliance is the firmware's to write, from the parameter file's [app], so it has no option)."""
    out = []
    for f, opt, nominal in (("slope_factor", "--slope-factor", 1.0), ("link_mass_scale", "--link-mass-scale", 1.0),
                            ("torso_mass_scale", "--torso-mass-scale", 1.0),
                            ("rotor_inertia_scale", "--rotor-inertia-scale", 1.0), ("slope_deg", "--slope-deg", 0.0),
                            ("cross_slope_deg", "--cross-slope-deg", 0.0), ("bumps_mm", "--bumps-mm", 0.0)):
        val = getattr(v, f)
        if val != nominal:
            out += [opt, repr(float(val))]
    if v.latency_s:
        out += ["--latency-ms", repr(v.latency_s * 1000.0)]
    if v.friction is not None:
        out += ["--friction", repr(float(v.friction))]
    if v.bumps_mm:
        out += ["--bumps-seed", str(int(v.bumps_seed)), "--bumps-shape", v.bumps_shape]
    if v.push is not None:
        out += ["--push", v.push.arg()]
    return out


def _world_setup(a):
    """(Variant, WalkRecorder or None, feet origin or None) of the bridge's options; ValueError names the
    option and its range."""
    from dataclasses import replace
    from marcha.physics import disturb
    from marcha.physics.variant import Variant
    push = disturb.parse_push(a.push) if a.push else None
    v = Variant(name="bridge", slope_factor=a.slope_factor, friction=a.friction, link_mass_scale=a.link_mass_scale,
                torso_mass_scale=a.torso_mass_scale, latency_s=a.latency_ms / 1000.0,
                rotor_inertia_scale=a.rotor_inertia_scale, slope_deg=a.slope_deg, cross_slope_deg=a.cross_slope_deg,
                bumps_mm=a.bumps_mm, bumps_seed=a.bumps_seed, bumps_shape=a.bumps_shape, push=push)
    names = {"slope_factor": "--slope-factor", "link_mass_scale": "--link-mass-scale",
             "torso_mass_scale": "--torso-mass-scale", "latency_s": "--latency-ms (as s)",
             "rotor_inertia_scale": "--rotor-inertia-scale", "slope_deg": "--slope-deg",
             "cross_slope_deg": "--cross-slope-deg", "bumps_mm": "--bumps-mm", "bumps_seed": "--bumps-seed",
             "bumps_shape": "--bumps-shape",
             "friction": "--friction"}
    try:
        v.check()
    except ValueError as e:
        msg = str(e).replace("variant bridge: ", "")
        for f, opt in names.items():
            if msg.startswith(f + " ="):
                msg = opt + msg[len(f):]
        raise ValueError(msg) from None
    if push is not None and a.no_stand:
        raise ValueError("--push needs the stand (the walk's start is the first goal change after its release): "
                         "drop --no-stand")
    if a.stop_on_fall and not a.record:
        raise ValueError("--stop-on-fall needs --record")
    feet = None
    gait = None
    if a.params or push is not None or a.steps is not None:
        from marcha.gait import reference
        from marcha.gait.paramfile import defaults_param_file, load_param_file
        pf = load_param_file(a.params) if a.params else defaults_param_file()
        gait = pf.params.gait
        if a.steps is not None:
            if not 2 <= a.steps <= 200:
                raise ValueError(f"--steps {a.steps} outside 2..200")
            gait = replace(gait, k=a.steps)
        if a.params:
            ref = reference.reference(gait)
            feet = tuple(float(c) for c in ref.foot[0, :, :2].mean(axis=0))
    if feet is None and a.bumps_mm > 0:
        feet = (0.0, 0.0)
    recorder = None
    if a.record or push is not None:
        from marcha.physics.recorder import WalkRecorder
        t = disturb.push_time_s(push, gait) if push is not None else None
        recorder = WalkRecorder(push, t, stop_on_fall=a.stop_on_fall)
        v = replace(v, push=None)      # the recorder applies it at the walk's time
    return v, recorder, feet


if __name__ == "__main__":
    sys.exit(main())
