"""A commanded walk with the firmware in the loop: the SITL on the physics world, steered by WALK
commands at given times (docs/firmware.md "Commanded walking"), and what the physics robot did.

``run_drive(cmds)``: the SITL runs a `--script` (HELLO, the parameters with no link supervision,
TORQUE on, the first command's WALK, PLAN, START at START_US, each further command's WALK at its
time after START, quit when the walk has ended and stood for STAND_S) with `--physics` on
`python -m marcha.physics.bridge --trace` (the torso pose every 10 ms) on the model clock, so the
same commands give the same figures bit for bit. The firmware's answers (ACK/NACK of every WALK,
EVENT WALK_FROM, STEP, WALK_DONE) come back from its host link output.

``figures(result)``: per step, the footstep the firmware planned (STEP: its command, the pivot) and
the torso's mean pose over that step's time in the physics world (the mean takes out the lateral
sway); the commanded heading (the sum of the planned pivots) against the torso's yaw, the commanded
travel (the sum of the footprints' forward and lateral travel) against the torso's, per command
segment and in total. A fall is the torso below 60 % of its standing height or tilted past 45 deg.
"""
from __future__ import annotations

import math
import shlex
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

START_US = 1_500_000        # the script's START
STAND_S = 3.0               # the script quits this long after the walk's planned end
TIMEOUT_S = 900.0


class DriveError(ValueError):
    pass


@dataclass(frozen=True)
class Command:
    """WALK at t_s seconds after START (t_s 0: the command the walk starts with)."""
    t_s: float
    forward_mm: int = 0
    lateral_mm: int = 0
    turn_deg: float = 0.0
    stop: bool = False

    @property
    def turn_cdeg(self) -> int:
        return int(round(self.turn_deg * 100))


def _walk_ranges() -> dict[str, tuple[int, int]]:
    from marcha.device.protocol import PROTOCOL
    return {f.name: (f.min, f.max) for f in PROTOCOL.by_name["WALK"].fields}


def check(cmds: list[Command]) -> None:
    """The commands against the WALK message's ranges and their order: DriveError naming the field,
    the value and the range (the firmware narrows them further by the gait's reach and refuses with
    NACK RANGE: run_drive reports that)."""
    if not cmds:
        raise DriveError("no command")
    if cmds[0].t_s != 0 or cmds[0].stop:
        raise DriveError("the first command is the walk's start: at 0 s and not a stop")
    r = _walk_ranges()
    for i, c in enumerate(cmds):
        if i and c.t_s <= cmds[i - 1].t_s:
            raise DriveError(f"command {i + 1}: at {c.t_s:g} s, not after the one before ({cmds[i - 1].t_s:g} s)")
        for name, v in (("forward_mm", c.forward_mm), ("lateral_mm", c.lateral_mm), ("turn_cdeg", c.turn_cdeg)):
            lo, hi = r[name]
            if not lo <= v <= hi:
                shown = {"forward_mm": ("forward", "mm", 1), "lateral_mm": ("lateral", "mm", 1),
                         "turn_cdeg": ("turn", "deg", 100)}[name]
                raise DriveError(f"command {i + 1} (at {c.t_s:g} s): {shown[0]} {v / shown[2]:g} {shown[1]} is "
                                 f"outside {lo / shown[2]:g}..{hi / shown[2]:g} {shown[1]}")
    if not cmds[-1].stop:
        raise DriveError("the last command must be a stop (the walk goes on until one)")


def parse_script(text: str) -> list[Command]:
    """A drive script: one command a line, `T FORWARD_MM LATERAL_MM TURN_DEG` or `T stop` (T seconds
    after START; '#' starts a comment). DriveError names the line."""
    out = []
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        try:
            t = float(parts[0])
            if len(parts) == 2 and parts[1] == "stop":
                out.append(Command(t, stop=True))
            elif len(parts) == 4:
                out.append(Command(t, int(parts[1]), int(parts[2]), float(parts[3])))
            else:
                raise ValueError
        except ValueError:
            raise DriveError(f"line {n}: {raw.strip()!r} is not 'T FORWARD_MM LATERAL_MM TURN_DEG' or 'T stop'") from None
    check(out)
    return out


def drive_script(cmds: list[Command], params=None, quit_us: int | None = None) -> str:
    """The SITL `--script` of the commands (params: a marcha.gait.paramfile.ParamFile, default the
    defaults). quit_us default: the last command's time + a step per step the firmware may still play
    after it (the latency, 8 steps) + STAND_S."""
    from marcha.device.protocol import PROTOCOL
    from marcha.device.sitl import script_line
    from marcha.gait.paramfile import GROUP_ORDER, defaults_param_file, field_names
    check(cmds)
    pf = params or defaults_param_file()
    wire = pf.wire_values()
    app = list(wire["app"])
    app[field_names("app").index("link_timeout_ms")] = 0
    lines = [script_line(20_000, "HELLO", 1, protocol_version=PROTOCOL.version)]
    seq = 2
    for i, g in enumerate(GROUP_ORDER):
        vals = {"gait": wire["gait"], "ga": wire["ga"], "app": app}[g]
        lines.append(script_line(30_000 + 10_000 * i, "SET_PARAMS", seq, group=i, count=len(vals), values=vals))
        seq += 1

    def walk(t_us: int, c: Command) -> str:
        return script_line(t_us, "WALK", seq, forward_mm=c.forward_mm, lateral_mm=c.lateral_mm,
                           turn_cdeg=c.turn_cdeg, stop=int(c.stop))
    lines.append(script_line(100_000, "TORQUE", seq, on=1))
    seq += 1
    lines.append(walk(150_000, cmds[0]))
    seq += 1
    lines.append(script_line(200_000, "PLAN", seq))
    seq += 1
    lines.append(script_line(START_US, "START", seq))
    seq += 1
    for c in cmds[1:]:
        lines.append(walk(START_US + int(round(c.t_s * 1e6)), c))
        seq = seq % 255 + 1
    t_step = pf.params.gait.T
    if quit_us is None:
        quit_us = START_US + int(round((cmds[-1].t_s + 8 * t_step + STAND_S) * 1e6))
    lines.append(f"{int(quit_us)} quit")
    return "\n".join(lines) + "\n"


@dataclass
class DriveResult:
    cmds: list[Command]
    step_s: float                         # the gait's step period
    start_s: float                        # the walk's START on the trace's clock
    answers: list[tuple[str, dict]] = field(default_factory=list)   # ACK / NACK of each WALK, in order
    events: list[tuple[str, int, int]] = field(default_factory=list)  # (name, detail, value)
    steps: list[dict] = field(default_factory=list)                   # STEP messages
    trace: dict = field(default_factory=dict)                         # time_s, x_m, y_m, z_m, roll/pitch/yaw_deg
    log_records: int = 0                  # LOG records received
    log_gaps: int = 0                     # LOG indices missing between the first and the last received
    plans_late: int = 0                   # EVENT PLAN_LATE

    @property
    def nacks(self) -> list[dict]:
        return [v for name, v in self.answers if name == "NACK"]


def run_drive(cmds: list[Command], params=None, binary: Path | None = None, timeout: float = TIMEOUT_S,
              keep: Path | None = None) -> DriveResult:
    """The commands with the firmware in the loop on the physics world (see the module's doc)."""
    from marcha.device import sitl
    from marcha.device.codec import FrameDecoder, ProtocolError, unpack
    from marcha.device.protocol import PROTOCOL
    from marcha.gait.paramfile import defaults_param_file
    pf = params or defaults_param_file()
    script = drive_script(cmds, pf)
    binary = Path(binary) if binary else sitl.BINARY
    if not binary.exists():
        binary = sitl.build()
    walk_id = PROTOCOL.by_name["WALK"].id
    with tempfile.TemporaryDirectory(prefix="marcha-drive-") as tmp:
        d = Path(keep) if keep else Path(tmp)
        d.mkdir(parents=True, exist_ok=True)
        (d / "drive.script").write_text(script, encoding="ascii")
        trace_path = d / "trace.csv"
        bridge = " ".join(shlex.quote(a) for a in [sys.executable, "-m", "marcha.physics.bridge",
                                                   "--trace", str(trace_path)])
        args = [str(binary), "--script", str(d / "drive.script"), "--eeprom", str(d / "eeprom.bin"), "--speed", "0",
                "--clock", "model", "--physics", bridge]
        try:
            r = subprocess.run(args, capture_output=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            raise DriveError(f"the SITL did not end within {timeout:.0f} s") from None
        if r.returncode != 0 or not trace_path.exists():
            err = r.stderr.decode(errors="replace").strip().splitlines()
            raise DriveError(f"the SITL exited with code {r.returncode}: " + " | ".join(err[-3:]))
        tr = np.genfromtxt(trace_path, delimiter=",", names=True)
    res = DriveResult(cmds, pf.params.gait.T, START_US / 1e6)
    last_index = 0
    res.trace = {"time_s": tr["time_s"], "x_m": tr["torso_x_m"], "y_m": tr["torso_y_m"], "z_m": tr["torso_z_m"],
                 "roll_deg": tr["roll_deg"], "pitch_deg": tr["pitch_deg"], "yaw_deg": tr["yaw_deg"]}
    for f in FrameDecoder().feed(r.stdout):
        if isinstance(f, ProtocolError):
            continue
        try:
            name, v = unpack(f.type, f.payload)
        except (ProtocolError, ValueError, KeyError):
            continue
        if name == "EVENT":
            res.events.append((PROTOCOL.event_name(v["code"]), v["detail"], v["value"]))
        elif name == "STEP":
            res.steps.append(v)
        elif name == "LOG":
            if res.log_records:
                res.log_gaps += max(0, v["index"] - last_index - 1)
            last_index = v["index"]
            res.log_records += 1
        elif name in ("ACK", "NACK") and v["ref_type"] == walk_id:
            res.answers.append((name, v))
    return res


def _unwrap_deg(a: np.ndarray) -> np.ndarray:
    return np.degrees(np.unwrap(np.radians(a)))


def figures(res: DriveResult) -> dict:
    """What the firmware planned and what the physics robot did (see the module's doc)."""
    tr = res.trace
    t, x, y = tr["time_s"], tr["x_m"] * 1000.0, tr["y_m"] * 1000.0
    yaw = _unwrap_deg(tr["yaw_deg"])
    z = tr["z_m"]
    z0 = float(z[np.searchsorted(t, res.start_s)])   # standing, at START
    tilt = np.maximum(np.abs(tr["roll_deg"]), np.abs(tr["pitch_deg"]))
    bad = (z < 0.6 * z0) | (tilt > 45.0)
    fell_at = float(t[np.argmax(bad)]) if bad.any() else None
    done = [v for n, _, v in res.events if n == "WALK_DONE"]
    k = len(res.steps) - 1 if res.steps else 0        # the last STEP is the end's landing
    # the walk's steps on the trace: step j plays from START + (j + 1) T (after the start phase of one step)
    rows = []
    for s in res.steps[:-1] if res.steps else []:
        j = s["step"]
        a, b = res.start_s + (j + 1) * res.step_s, res.start_s + (j + 2) * res.step_s
        sel = (t >= a - res.step_s / 2) & (t < b + res.step_s / 2)    # a gait cycle about the step: no sway
        if not sel.any():
            continue
        rows.append({"step": j, "forward_mm": s["forward_mm"], "lateral_mm": s["lateral_mm"],
                     "turn_deg": s["turn_cdeg"] / 100.0, "x_mm": float(x[sel].mean()), "y_mm": float(y[sel].mean()),
                     "yaw_deg": float(yaw[sel].mean())})
    i0 = int(np.searchsorted(t, res.start_s))
    stand = t >= (t[-1] - 0.5)
    out = {"fell_at_s": fell_at, "walk_done": bool(done), "steps": k, "rows": rows,
           "log_records": res.log_records, "log_gaps": res.log_gaps,
           "plans_late": sum(1 for n, _, _ in res.events if n == "PLAN_LATE"),
           "nacks": len(res.nacks), "walk_from": [v for n, _, v in res.events if n == "WALK_FROM"],
           "heading_cmd_deg": float(sum(s["turn_cdeg"] for s in res.steps) / 100.0),
           "heading_deg": float(yaw[stand].mean() - yaw[i0]),
           "travel_cmd_mm": float(sum(math.hypot(s["forward_mm"], s["lateral_mm"]) for s in res.steps[:-1])),
           "travel_mm": float(math.hypot(x[stand].mean() - x[i0], y[stand].mean() - y[i0]))}
    path = [(x[i0], y[i0])] + [(r["x_mm"], r["y_mm"]) for r in rows] + [(float(x[stand].mean()), float(y[stand].mean()))]
    out["path_mm"] = float(sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(path, path[1:])))
    # per command: its answer (the WALKs' ACK/NACK in order), the step it took effect from (the
    # WALK_FROM events in order, one per accepted command after the first) and its steps up to the next's
    froms = iter(out["walk_from"])
    taken = []
    for i, c in enumerate(res.cmds):
        ans = res.answers[i][0] if i < len(res.answers) else None
        if ans != "ACK":
            continue
        taken.append((i, c, 0 if i == 0 else next(froms, None)))
    segs = []
    for n, (i, c, j0) in enumerate(taken):
        j1 = taken[n + 1][2] if n + 1 < len(taken) else None
        if j0 is None or c.stop:
            continue
        sel = [r for r in rows if r["step"] >= j0 and (j1 is None or r["step"] <= j1)]
        if len(sel) < 2:
            continue
        segs.append({"cmd": i + 1, "from_step": j0, "to_step": sel[-1]["step"], "forward_mm": c.forward_mm,
                     "lateral_mm": c.lateral_mm, "turn_deg": c.turn_deg,
                     "turn_cmd_deg": float(sum(r["turn_deg"] for r in sel[:-1])),
                     "yaw_deg": sel[-1]["yaw_deg"] - sel[0]["yaw_deg"],
                     "travel_cmd_mm": float(sum(math.hypot(r["forward_mm"], r["lateral_mm"]) for r in sel[:-1])),
                     "travel_mm": math.hypot(sel[-1]["x_mm"] - sel[0]["x_mm"], sel[-1]["y_mm"] - sel[0]["y_mm"]),
                     "steps": len(sel) - 1})
    out["refused"] = [i + 1 for i, (name, _) in enumerate(res.answers) if name == "NACK"]
    out["segments"] = segs
    return out


def format_figures(f: dict) -> list[str]:
    """The figures as the CLI prints them, labelled [physics, firmware in the loop]."""
    L = ["commanded walk [physics, firmware in the loop]: "
         + (f"FELL at {f['fell_at_s']:.2f} s" if f["fell_at_s"] is not None else "no fall")
         + f", {f['steps']} steps, " + ("WALK_DONE" if f["walk_done"] else "no WALK_DONE")
         + f", {f['nacks']} command(s) refused, {f['log_records']} LOG records ({f['log_gaps']} missing), "
         f"{f['plans_late']} plan(s) late",
         f"  heading: planned pivots {f['heading_cmd_deg']:+.1f} deg, torso yaw {f['heading_deg']:+.1f} deg",
         f"  travel: commanded {f['travel_cmd_mm']:.0f} mm, torso start to end {f['travel_mm']:.0f} mm "
         f"(path {f['path_mm']:.0f} mm)",
         "  | command | steps (from) | forward, lateral mm, turn deg | planned pivots | yaw | commanded travel | travel |",
         "  |---|---|---|---:|---:|---:|---:|"]
    for s in f["segments"]:
        L.append(f"  | {s['cmd']} | {s['steps']} ({s['from_step']}) | {s['forward_mm']}, {s['lateral_mm']}, "
                 f"{s['turn_deg']:g} | {s['turn_cmd_deg']:+.1f} deg | {s['yaw_deg']:+.1f} deg "
                 f"({s['yaw_deg'] / max(1, s['steps']):+.1f}/step) | {s['travel_cmd_mm']:.0f} mm | {s['travel_mm']:.0f} mm |")
    return L


# the steady commands `python -m marcha.inloop.drive` measures (forward mm, lateral mm, pivot deg a step)
TABLE_CMDS = [(0, 0, 10), (0, 0, 20), (0, 0, 30), (0, 0, 40), (30, 0, 10), (30, 0, 20), (30, 0, 30), (30, 0, 40),
              (30, 10, 0), (50, 0, 0), (-40, 0, 0), (0, 5, 0), (0, 10, 0), (0, -10, 0)]


def steady_table(cmds=TABLE_CMDS, seconds: float = 10.0, progress=None) -> list[str]:
    """Each command held from START (turns: after 2 s straight at its forward) for `seconds`, then a
    stop, with the firmware in the loop on the physics world: a markdown table of what the robot did."""
    L = ["| forward mm | lateral mm | pivot deg a step | fell | steps | yaw a step (deg) | displacement a step (mm) |",
         "|---:|---:|---:|---|---:|---:|---:|"]
    for fwd, lat, turn in cmds:
        cs = ([Command(0.0, fwd, lat, 0.0), Command(2.0, fwd, lat, float(turn))] if turn else [Command(0.0, fwd, lat, 0.0)])
        cs.append(Command(cs[-1].t_s + seconds, stop=True))
        f = figures(run_drive(cs))
        seg = [s for s in f["segments"] if s["cmd"] == len(cs) - 1]
        fell = "no" if f["fell_at_s"] is None else f"at {f['fell_at_s'] - START_US / 1e6:.1f} s"
        if seg and f["fell_at_s"] is None:
            s = seg[0]
            L.append(f"| {fwd} | {lat} | {turn} | {fell} | {s['steps']} | {s['yaw_deg'] / s['steps']:+.1f} | "
                     f"{s['travel_mm'] / s['steps']:.1f} |")
        else:
            L.append(f"| {fwd} | {lat} | {turn} | {fell} | {f['steps']} | - | - |")
        if progress:
            progress(L[-1])
    return L


if __name__ == "__main__":
    print("\n".join(steady_table(progress=lambda l: print(l, file=sys.stderr, flush=True))))
