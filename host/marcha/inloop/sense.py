"""The firmware's state estimate against the physics world's truth, with the firmware in the loop.

``measure()``: the SITL walks a `--script` (marcha.device.sitl.walk_script: the defaults, [gait] k
steps, 3 s standing first so the gyro calibrates) on `python -m marcha.physics.bridge --sensors`
(lockstep interface version 2: the physics world's MPU-6050 and force cells, docs/physics.md
"Sensors"), asking GET_SENSORS every 0.25 s. The firmware's LOG records (roll, pitch, the measured
ZMP, the estimated CoM, each foot's force) are compared with the bridge's truth (the torso's
attitude from its trace, the floor's CoPs and forces and the true CoM from its sensor trace, which
the firmware never sees), interpolated at the records' times.

``python -m marcha.inloop.sense [--seed N] [--steps K]`` prints the figures [physics, firmware in
the loop]; the seed draws the sensor parts' spread (bias, noise, the cells' gains) from robot.toml's
ranges. host/tests/test_sense_sitl.py holds them to their bounds.
"""
from __future__ import annotations

import argparse
import csv
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

BAM16_DEG = 360.0 / 65536.0
START_US = 3_000_000          # START: after 3 s standing (the IMU's rest calibration)
SENSORS_FROM_US = 2_000_000   # GET_SENSORS from here, every SENSORS_EVERY_US, until the script ends
SENSORS_EVERY_US = 250_000
STEADY_N = 1.5                # a record's feet's loads "hold steady": each within 1.5 N over +-15 ms
STEADY_S = 0.015


@dataclass
class SenseFigures:
    steps: int
    records: int
    events: list[str]
    flags: np.ndarray             # LOG.est_flags
    att_err_deg: np.ndarray       # |(roll, pitch) estimated - true| per record
    roll_err_deg: np.ndarray
    pitch_err_deg: np.ndarray
    cop_ok: np.ndarray            # records with the measured ZMP valid and >= 1 N on the floor
    cop_steady: np.ndarray        # ... of them, the feet's loads steady
    cop_err_mm: np.ndarray        # |(ZMP - CoM) estimated - (floor CoP - CoM) true| per record (cop_ok)
    foot_rel_err: list[np.ndarray]   # per foot: (cells - floor) / floor where the floor carries >= 2 N
    replies: list[dict]           # SENSORS, with "t_s" (the request's time) and the truth's roll/pitch there

    @staticmethod
    def rms(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(np.asarray(x) ** 2)))

    @property
    def att_rms_deg(self) -> float:
        return self.rms(self.att_err_deg)

    @property
    def cop_rms_mm(self) -> float:
        return self.rms(self.cop_err_mm)

    @property
    def cop_steady_rms_mm(self) -> float:
        return self.rms(self.cop_err_mm[self.cop_steady[self.cop_ok]])

    def lines(self) -> list[str]:
        from marcha.sense import estimator as est
        f = self.flags
        out = [f"[physics, firmware in the loop] the defaults, {self.steps} steps: {self.records} LOG records, "
               f"{len(self.replies)} SENSORS replies; events {', '.join(sorted(set(self.events)))}",
               f"estimate valid: attitude {100 * np.mean(f & est.F_ATTITUDE > 0):.1f} %, soles "
               f"{100 * np.mean(f & est.F_SOLES > 0):.1f} %, measured ZMP {100 * np.mean(f & est.F_ZMP > 0):.1f} % of the records",
               f"attitude vs the torso's: RMS {self.att_rms_deg:.2f} deg (roll {self.rms(self.roll_err_deg):.2f}, pitch "
               f"{self.rms(self.pitch_err_deg):.2f}), max {self.att_err_deg.max():.2f} deg",
               f"CoP (measured ZMP - estimated CoM) vs the floor's (its CoP - the true CoM): RMS {self.cop_rms_mm:.2f} mm "
               f"over {self.cop_ok.sum()} records, max {self.cop_err_mm.max():.1f} mm; RMS {self.cop_steady_rms_mm:.2f} mm "
               f"over the {(self.cop_ok & self.cop_steady).sum()} whose feet's loads hold within {STEADY_N} N over "
               f"+-{1000 * STEADY_S:.0f} ms"]
        for name, e in zip(("right", "left"), self.foot_rel_err):
            out.append(f"{name} foot's force from its cells vs the floor's (>= 2 N): RMS {100 * self.rms(e):.1f} % "
                       f"over {len(e)} records")
        if self.replies:
            e = np.array([np.hypot(r["roll_bam16"] * BAM16_DEG - r["true_roll_deg"],
                                   r["pitch_bam16"] * BAM16_DEG - r["true_pitch_deg"]) for r in self.replies])
            cal = sum(r["imu_calibrated"] == 1 for r in self.replies)
            faults = sum(r["imu_fault"] != 0 or r["sole_faults"] != 0 for r in self.replies)
            out.append(f"GET_SENSORS: {cal} of {len(self.replies)} replies calibrated, {faults} with a fault; "
                       f"their attitude vs the torso's RMS {self.rms(e):.2f} deg")
        return out


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def _at(rows: list[dict], t_s: np.ndarray, key: str) -> np.ndarray:
    ts = np.array([r["time_s"] for r in rows])
    return np.interp(t_s, ts, np.array([r[key] for r in rows]))


def measure(steps: int | None = None, seed: int = 1, bridge_args: tuple[str, ...] = ()) -> SenseFigures:
    """A walk of the defaults (steps: [gait] k, default the defaults') on the physics world, measured."""
    from marcha.device import sitl
    from marcha.device.protocol import PROTOCOL
    from marcha.gait.paramfile import defaults_param_file, field_names
    if steps is None:
        steps = defaults_param_file().wire_values()["gait"][field_names("gait").index("k")]
    script = sitl.walk_script(steps=steps, start_us=START_US).strip().splitlines()
    quit_line = script.pop()
    t_end = int(quit_line.split()[0])
    asks = list(range(SENSORS_FROM_US, t_end - 100_000, SENSORS_EVERY_US))
    script += [sitl.script_line(t, "GET_SENSORS", 100 + i) for i, t in enumerate(asks)]
    script.sort(key=lambda l: int(l.split()[0]))
    with tempfile.TemporaryDirectory() as d:
        sens, trace = Path(d) / "sensors.csv", Path(d) / "trace.csv"
        bridge = " ".join([sys.executable, "-m", "marcha.physics.bridge", "--sensors", str(sens), "--trace", str(trace),
                           "--trace-every-ms", "1", "--seed", str(seed), *bridge_args])
        out = sitl.run_script("\n".join(script + [quit_line]) + "\n", physics=bridge, speed=0)
        S, TR = _rows(sens), _rows(trace)
    msgs = sitl.decode_output(out)
    logs = [m for n, m in msgs if n == "LOG"]
    if not logs:
        raise RuntimeError("the walk sent no LOG record")
    replies = [dict(m) for n, m in msgs if n == "SENSORS"]
    if len(replies) != len(asks):
        raise RuntimeError(f"{len(asks)} GET_SENSORS asked, {len(replies)} SENSORS replies")
    for r, t in zip(replies, asks):
        r["t_s"] = t / 1e6
        r["true_roll_deg"] = float(_at(TR, np.array([t / 1e6]), "roll_deg")[0])
        r["true_pitch_deg"] = float(_at(TR, np.array([t / 1e6]), "pitch_deg")[0])
    events = [PROTOCOL.event_name(m["code"]) for n, m in msgs if n == "EVENT"]
    t = np.array([l["time_us"] for l in logs]) / 1e6
    flags = np.array([l["est_flags"] for l in logs])
    er = np.array([l["roll_bam16"] for l in logs]) * BAM16_DEG - _at(TR, t, "roll_deg")
    ep = np.array([l["pitch_bam16"] for l in logs]) * BAM16_DEG - _at(TR, t, "pitch_deg")
    # the CoP: the measured ZMP relative to the estimated CoM against the floor's CoP (both feet) relative
    # to the true CoM, turned into the torso's heading (the truth is in the world, the firmware's level frame
    # follows the heading): the CoP's error and the CoM estimate's together
    from marcha.sense import estimator as est
    fr, fl = _at(S, t, "right_force_mn"), _at(S, t, "left_force_mn")
    ok = ((flags & est.F_ZMP) != 0) & (fr + fl > 1000.0)
    w = np.maximum(fr + fl, 1.0)
    cop = np.stack([(fr * _at(S, t, "right_cop_x_um") + fl * _at(S, t, "left_cop_x_um")) / w,
                    (fr * _at(S, t, "right_cop_y_um") + fl * _at(S, t, "left_cop_y_um")) / w], 1)
    rel = cop - np.stack([_at(S, t, "com_x_um"), _at(S, t, "com_y_um")], 1)
    yaw = np.radians(_at(TR, t, "yaw_deg"))
    true_rel = np.stack([np.cos(yaw) * rel[:, 0] + np.sin(yaw) * rel[:, 1],
                         -np.sin(yaw) * rel[:, 0] + np.cos(yaw) * rel[:, 1]], 1) / 1000.0
    est_rel = np.array([[l["zmp_meas_x_um"] - 10 * l["com_meas_10um"][0], l["zmp_meas_y_um"] - 10 * l["com_meas_10um"][1]]
                        for l in logs]) / 1000.0
    st = np.array([r["time_s"] for r in S])
    frm, flm = np.array([r["right_force_mn"] for r in S]), np.array([r["left_force_mn"] for r in S])
    near = [(st >= x - STEADY_S) & (st <= x + STEADY_S) for x in t]
    steady = np.array([np.ptp(frm[m]) < 1000 * STEADY_N and np.ptp(flm[m]) < 1000 * STEADY_N for m in near])
    foot = []
    for k, name in enumerate(("right", "left")):
        tf = _at(S, t, f"{name}_force_mn")
        m = tf > 2000
        got = np.array([l["foot_force_mn"][k] for l in logs])
        foot.append((got[m] - tf[m]) / tf[m])
    return SenseFigures(steps=steps, records=len(logs), events=events, flags=flags, att_err_deg=np.hypot(er, ep),
                        roll_err_deg=er, pitch_err_deg=ep, cop_ok=ok, cop_steady=steady,
                        cop_err_mm=np.linalg.norm(est_rel[ok] - true_rel[ok], axis=1), foot_rel_err=foot,
                        replies=replies)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m marcha.inloop.sense", description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=1, help="the physics world's sensor parts' draw (default 1)")
    ap.add_argument("--steps", type=int, default=None, help="[gait] k (default the defaults')")
    a = ap.parse_args(argv)
    if a.steps is not None:
        from marcha.gait.params import SPECS
        k = next(sp for sp in SPECS["gait"] if sp.name == "k")
        if not k.min <= a.steps <= k.max:
            ap.error(f"--steps {a.steps}: gait.k expects {k.min:g}..{k.max:g} steps")
    for line in measure(steps=a.steps, seed=a.seed).lines():
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
