"""One walk with the firmware in the loop: the SITL plays a parameter file on a physics world.

``run_case(walk, variant)``: the SITL runs a `--script` walk (marcha.device.sitl.walk_script: the
file's [gait], [ga] and [app] groups uploaded with SET_PARAMS, [gait] k = walk.steps, TORQUE on,
PLAN, START at START_US) with `--physics` on `python -m marcha.physics.bridge` and the variant's
options (marcha.physics.bridge.variant_options), the bridge recording the walk
(marcha.physics.recorder). The record's rows are put on the walk's time (0 = the first goal change
after the stand's release) and measured by marcha.physics.walk_figures.metrics against marcha.optimize's plan
of the same parameters (``Walk.plan``: its gait reference, hip and joints; the firmware sends the
plan's goals within 2 units, docs/physics.md), the same figures as the Python playback's. The
servos' compliance is what the firmware writes at torque-on from [app], not the variant's.

The SITL's clock is the model clock (deterministic: the same case gives the same figures bit for bit
on any machine load). A case stops at a fall when ``stop_on_fall`` (the bridge closes the pipe).
"""
from __future__ import annotations

import hashlib
import shlex
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

import numpy as np

START_US = 1_500_000        # the script's START (the stand is released at about 0.12 s)
STAND_AFTER_US = 2_000_000  # the script ends this long after the walk's planned end
TIMEOUT_S = 900.0


class InLoopError(RuntimeError):
    pass


@dataclass(frozen=True)
class Walk:
    """What the SITL walks: a parameter file (marcha.gait.paramfile.ParamFile, overrides applied) with
    [gait] k = steps; label names it in the tables."""
    pf: object
    steps: int
    label: str

    @cached_property
    def toml(self) -> str:
        """The whole parameter set as a TOML file (the bridge reads it; the cache keys on it)."""
        from marcha.gait.paramfile import to_toml
        return to_toml(self.effective)

    @cached_property
    def effective(self):
        """The parameter file with [gait] k = steps."""
        ps = self.pf.params
        return replace(self.pf, params=replace(ps, gait=replace(ps.gait, k=int(self.steps))))

    @cached_property
    def plan(self):
        """marcha.optimize's plan of the walk (marcha.physics.walk.Trajectory): the reference of the figures."""
        from marcha.optimize.walks import walk_joints
        from marcha.physics import walk
        ref, q, hip = walk_joints(self.effective.params, "optimized")
        return walk.trajectory(ref, q, hip, self.label)

    def script(self) -> str:
        from marcha.device import sitl
        return sitl.walk_script(steps=int(self.steps), start_us=START_US, stand_after_us=STAND_AFTER_US,
                                params=self.pf)


def load_walk(path: str | None, steps: int | None = None, overrides=(), label: str | None = None) -> Walk:
    """A Walk of a parameter file (None: the defaults) with overrides ('group.field=value', applied as the
    file's own values and validated with it) and [gait] k = steps (None: the file's). ValueError
    (marcha.gait.paramfile.ParamFileRejected) names the file, the field and its range."""
    import json
    import tomllib
    from marcha.gait.paramfile import ParamFileRejected, defaults_param_file, load_param_file, parse_param_data
    src = str(path) if path else "defaults"
    if overrides:
        d = {}
        if path:
            text = Path(path).read_text(encoding="utf-8")
            try:
                d = json.loads(text) if Path(path).suffix.lower() == ".json" else tomllib.loads(text)
            except ValueError as e:
                raise ParamFileRejected(f"{path}: {e}") from None
        for o in overrides:
            g, f, v = parse_override(o)
            d.setdefault(g, {})[f] = v
        pf = parse_param_data(d, src + " " + " ".join(f"--set {o}" for o in overrides))
    else:
        pf = load_param_file(path) if path else defaults_param_file()
    pf.check_firmware()
    k = pf.params.gait.k if steps is None else int(steps)
    if not 2 <= k <= 200:
        raise ParamFileRejected(f"--steps {k}: outside 2..200")
    name = label or (Path(path).name if path else "defaults") + "".join(f" {o}" for o in overrides)
    return Walk(pf, k, name)


def parse_override(text: str) -> tuple[str, str, object]:
    """'group.field=value' -> (group, field, value as TOML reads it: 12, 0.5, true); ValueError says
    what is wrong."""
    import tomllib
    from marcha.gait.paramfile import ParamFileRejected
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise ParamFileRejected(f"--set {text!r}: GROUP.FIELD=VALUE (e.g. app.sag_fb=0)")
    key, val = text.split("=", 1)
    g, f = key.strip().split(".", 1)
    if g not in ("gait", "ga", "app"):
        raise ParamFileRejected(f"--set {text!r}: group {g!r}: one of gait, ga, app")
    try:
        v = tomllib.loads(f"v = {val.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        raise ParamFileRejected(f"--set {text!r}: value {val.strip()!r} is not a number or a TOML value") from None
    return g, f.strip(), v


@dataclass
class CaseResult:
    variant: object
    metrics: dict
    record: dict = field(repr=False, default_factory=dict)
    events: list = field(default_factory=list)
    stderr: str = ""


def bridge_command(walk: Walk, variant, params_path: Path, record_path: Path, stop_on_fall: bool) -> str:
    from marcha.physics.bridge import variant_options
    args = [sys.executable, "-m", "marcha.physics.bridge", "--params", str(params_path), "--steps", str(walk.steps),
            "--record", str(record_path)] + (["--stop-on-fall"] if stop_on_fall else []) + variant_options(variant)
    return " ".join(shlex.quote(a) for a in args)


def _events(out: bytes) -> list[str]:
    """The EVENT names of the SITL's host link output (a frame cut by a stopped run is skipped)."""
    from marcha.device.codec import FrameDecoder, ProtocolError, unpack
    from marcha.device.protocol import PROTOCOL
    names = []
    ev = PROTOCOL.by_name["EVENT"].id
    for f in FrameDecoder().feed(out):
        if isinstance(f, ProtocolError) or f.type != ev:
            continue
        try:
            _, vals = unpack(f.type, f.payload)
        except (ProtocolError, ValueError, KeyError):      # a malformed frame is not an event
            continue
        names.append(PROTOCOL.event_name(vals["code"]))
    return names


def run_case(walk: Walk, variant, stop_on_fall: bool = True, binary: Path | None = None,
             timeout: float = TIMEOUT_S, keep: Path | None = None) -> CaseResult:
    """The walk on one world with the firmware in the loop; its figures (marcha.physics.walk_figures.metrics)
    against the walk's plan. keep: a folder to leave the record (record.npz), the script and the
    bridge's stderr in."""
    from marcha.device import sitl
    from marcha.physics import recorder
    binary = Path(binary) if binary else sitl.BINARY
    if not binary.exists():
        binary = sitl.build()
    with tempfile.TemporaryDirectory(prefix="marcha-inloop-") as tmp:
        d = Path(keep) if keep else Path(tmp)
        d.mkdir(parents=True, exist_ok=True)
        (d / "params.toml").write_text(walk.toml, encoding="utf-8")
        (d / "walk.script").write_text(walk.script(), encoding="ascii")
        rec_path = d / "record.npz"
        if rec_path.exists():
            rec_path.unlink()
        cmd = bridge_command(walk, variant, d / "params.toml", rec_path, stop_on_fall)
        args = [str(binary), "--script", str(d / "walk.script"), "--eeprom", str(d / "eeprom.bin"), "--speed", "0",
                "--clock", "model", "--physics", cmd]
        try:
            r = subprocess.run(args, capture_output=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            raise InLoopError(f"{variant.name}: the SITL did not end within {timeout:.0f} s") from None
        err = r.stderr.decode(errors="replace")
        if not rec_path.exists():
            raise InLoopError(f"{variant.name}: the bridge wrote no record (SITL exit code {r.returncode}): "
                              + " | ".join(err.strip().splitlines()[-3:]))
        z = recorder.load(rec_path)
        if keep:
            (d / "stderr.txt").write_text(err, encoding="utf-8")
    if r.returncode != 0 and not (z["stopped"] and r.returncode == 3):
        raise InLoopError(f"{variant.name}: the SITL exited with code {r.returncode}: "
                          + " | ".join(err.strip().splitlines()[-3:]))
    return CaseResult(variant, figures(walk, variant, z), z, _events(r.stdout), err)


def figures(walk: Walk, variant, z: dict) -> dict:
    """marcha.physics.walk_figures.metrics of a bridge record against the walk's plan: the rows on walk time
    (from the walk's start as the recorder found it; the script's START + 1 ms if the robot fell
    before it), up to the plan's end + the standing second (walk.END_S)."""
    from marcha.physics import walk as pwalk
    from marcha.physics import walk_figures
    plan = walk.plan
    expected = START_US / 1e6 + 0.001
    t0 = z["walk_start_s"]
    if np.isnan(t0):
        if np.isnan(z["fell_at_s"]):
            raise InLoopError(f"{variant.name}: the firmware never walked (no goal change after the stand's release)")
        t0 = expected
    elif abs(t0 - expected) > 0.05:
        raise InLoopError(f"{variant.name}: the walk started at {t0:.3f} s, not at the script's START "
                          f"({expected:.3f} s): a goal change after the stand's release before START")
    keys = [k for k in pwalk.Record().__dict__]
    t = z["t"] - t0
    keep = t <= plan.duration_s + pwalk.END_S + pwalk.TICK_S + 1e-9
    rec = {k: z[k][keep] for k in keys}
    rec["t"] = t[keep]
    fell = None if np.isnan(z["fell_at_s"]) else float(z["fell_at_s"] - t0)
    if fell is not None and fell > plan.duration_s + pwalk.END_S + pwalk.TICK_S + 1e-9:
        fell = None
    pb = pwalk.Playback(plan, variant, rec, fell, [], 0)
    m = walk_figures.metrics(pb)
    m["walk_start_s"] = float(t0)
    m["engine"] = "sitl"
    m["push_at_s"] = m["push_impulse_ns"] = None
    if z["pushes"]:
        p = z["pushes"][0]
        m["push_at_s"] = float(z["release_s"] + p["start_s"] - t0)
        m["push_impulse_ns"] = float(p["impulse_ns"])
    return m


def cache_salt(binary: Path | None = None) -> str:
    """A digest of what a firmware-in-the-loop result depends on besides its parameters and world: the
    SITL binary (the firmware) and the physics package and robot data (the world, the bridge, the
    figures)."""
    from marcha.device import sitl
    import marcha
    h = hashlib.sha256()
    b = Path(binary) if binary else sitl.BINARY
    h.update(b.read_bytes() if b.exists() else b"no sitl")
    pkg = Path(marcha.__file__).parent
    for p in sorted((pkg / "physics").glob("*.py")) + [pkg / "data" / "robot.toml"]:
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]
