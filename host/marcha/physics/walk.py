"""Walk playback in the physics world.

A trajectory (joint angles per gait instant, from `marcha plan` / `marcha optimize` CSVs or made
in-process from a parameter file) is played as the firmware plays it: every 10 ms servo tick the
goals are the linear interpolation between the two instants around the tick (lib/app walk_tick,
modelled once in marcha.gait.playback, as the played trajectory of marcha.optimize.played),
clamped to the joint limits and converted to AX units with the joint map (half away from zero),
then the physics runs 10 ms. Each tick records the torso, soles, contact and torques;
marcha.physics.walk_figures turns the record into the walking figures, comparing with the gait
reference (ZMP, feet, phases), and plots it.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from marcha.gait import playback
from marcha.gait import sag_fb
from marcha.gait import reference as gait
from marcha.model import kinematics as kin
from marcha.model.robot import ROBOT
from marcha.physics.servo import CENTRE, UNITS_PER_DEG
from marcha.physics.variant import Variant
from marcha.physics.world import N_JOINTS, World

TICK_S = playback.TICK_S  # lib/app APP_TICK_US
SETTLE_S = 0.5            # standing at the first pose before the walk starts
END_S = 1.0               # standing at the last pose after it ends
FALL_TILT_DEG = 45.0


class WalkError(ValueError):
    pass


@dataclass
class Trajectory:
    t: np.ndarray            # (n,) s, uniform
    q: np.ndarray            # (n, 10) rad, the firmware's joint order
    hip: np.ndarray          # (n, 3) mm, the planned hip
    ref: gait.GaitRef        # the gait reference of the same grid (ZMP, feet, phases)
    label: str
    sag: sag_fb.SagPlay | None = None   # [app] sag_fb: the present-position feedback's inputs (None: off)

    @property
    def duration_s(self) -> float:
        return float(self.t[-1] - self.t[0])


def _grid_check(t: np.ndarray, ref: gait.GaitRef, source: str) -> None:
    if len(t) != len(ref.t) or np.abs((t - t[0]) - (ref.t - ref.t[0])).max() > 1e-3:
        raise WalkError(f"{source}: its time grid ({len(t)} rows, {t[-1] - t[0]:.3f} s) is not the gait "
                        f"reference's ({len(ref.t)} samples, {ref.t[-1] - ref.t[0]:.3f} s); give the "
                        f"parameter file it was made from (--params)")


def read_csv(path: str | Path, gait_params=None) -> Trajectory:
    """A trajectory CSV of `marcha optimize` (optimized.csv / smoothed.csv: t_s, hip_*_mm,
    right_q*_deg, left_q*_deg) or `marcha plan` (gait_reference.csv: q_r*_deg, q_l*_deg)."""
    path = Path(path)
    try:
        with path.open(newline="") as f:
            rows = list(csv.DictReader(f))
    except (OSError, UnicodeDecodeError) as e:
        raise WalkError(f"{path}: cannot read: {e}") from None
    if len(rows) < 2:
        raise WalkError(f"{path}: fewer than 2 rows")
    cols = rows[0].keys()
    if "right_q1_deg" in cols:
        qc = [f"right_q{j}_deg" for j in range(1, 6)] + [f"left_q{j}_deg" for j in range(1, 6)]
    elif "q_r1_deg" in cols:
        qc = [f"q_r{j}_deg" for j in range(1, 6)] + [f"q_l{j}_deg" for j in range(1, 6)]
    else:
        raise WalkError(f"{path}: no joint columns (right_q1_deg.. of marcha optimize or q_r1_deg.. of marcha plan)")
    need = ["t_s", "hip_x_mm", "hip_y_mm", "hip_z_mm"] + qc
    for c in need:
        if c not in cols:
            raise WalkError(f"{path}: missing column {c}")
    try:
        a = np.array([[float(r[c]) for c in need] for r in rows])
    except (TypeError, ValueError) as e:
        raise WalkError(f"{path}: a value is not a number: {e}") from None
    if not np.isfinite(a).all():
        raise WalkError(f"{path}: a value is not finite")
    t = a[:, 0]
    dt = np.diff(t)
    if (dt <= 0).any() or np.abs(dt - dt.mean()).max() > 1e-3:
        raise WalkError(f"{path}: t_s must rise on a uniform grid")
    from marcha.gait.params import default_params
    gp = gait_params if gait_params is not None else default_params().gait
    ref = gait.reference(gp)
    _grid_check(t, ref, str(path))
    return Trajectory(t, np.radians(a[:, 4:]), a[:, 1:4], ref, path.name)


def trajectory(ref: gait.GaitRef, q, hip, label: str, sag: sag_fb.SagPlay | None = None) -> Trajectory:
    """A walk on its gait reference's grid: joints (n, 10) rad in the firmware's order, hips (n, 3) mm
    (marcha.optimize.walks.walk_joints makes them from a parameter set)."""
    q, hip = np.asarray(q, dtype=float), np.asarray(hip, dtype=float)
    if q.shape != (len(ref), N_JOINTS) or hip.shape != (len(ref), 3):
        raise WalkError(f"{label}: joints {q.shape} / hips {hip.shape} do not match the reference's {len(ref)} samples")
    return Trajectory(ref.t.copy(), q, hip, ref, label, sag)


def tick_goals(traj: Trajectory, world: World) -> np.ndarray:
    """Goal units (K, 10) of the servo ticks at 0, 10, 20 ms ... over the trajectory, as the firmware
    (marcha.gait.playback: linear interpolation between instants, across window boundaries too),
    clamped to the joint limits, joint map, half away from zero. The ticks end at the trajectory's
    last instant: the firmware's further ticks (to the end of the last window) send that final pose,
    as the standing after the walk (END_S) does."""
    from marcha.physics.model import joint_limits_rad
    p = traj.ref.params
    tk = playback.ticks(len(traj.q), p.samples_per_step, playback.sample_period_us(p), playback.TICK_US)
    keep = tk.t <= traj.duration_s + 1e-9
    q = tk.at(traj.q)[keep]
    lo = np.concatenate([joint_limits_rad(kin.RIGHT)[0], joint_limits_rad(kin.LEFT)[0]])
    hi = np.concatenate([joint_limits_rad(kin.RIGHT)[1], joint_limits_rad(kin.LEFT)[1]])
    q = np.clip(q, lo, hi)
    return np.array([world.joint_to_units(row) for row in q])


class Feedback:
    """The firmware's sag feedback in the playback loop (lib/app walk_tick + servo tick, twin
    marcha.gait.sag_fb): per tick the correction of the estimated slope is added to the goals, the
    tick's READs (round-robin, reads_per_tick) see the present positions the servos had when the goals
    went out (the state at the end of the last tick), and the estimate takes them."""

    def __init__(self, traj: Trajectory, world: World):
        from marcha.physics.model import joint_limits_rad
        sp = traj.sag
        p = traj.ref.params
        self.sp, self.world = sp, world
        self.inst_us = playback.sample_period_us(p)
        tk = playback.ticks(len(traj.q), p.samples_per_step, self.inst_us, playback.TICK_US)
        keep = tk.t <= traj.duration_s + 1e-9
        step_us = p.samples_per_step * self.inst_us
        self.num = ((tk.t_us - (tk.t_us // step_us) * step_us) % self.inst_us)[keep]
        self.i0, self.i1 = tk.i0[keep], tk.i1[keep]
        self.base = tk.at(traj.q)[keep]
        self.lo = np.concatenate([joint_limits_rad(kin.RIGHT)[0], joint_limits_rad(kin.LEFT)[0]])
        self.hi = np.concatenate([joint_limits_rad(kin.RIGHT)[1], joint_limits_rad(kin.LEFT)[1]])
        self.fb = sag_fb.SagFb(sp.ff, sp.gain_pct)
        self.cursor = 0
        self.slopes: list = []

    def __len__(self) -> int:
        return len(self.base)

    def goals(self, k: int) -> np.ndarray:
        """Tick k's goal units; records them and does the tick's reads."""
        duty = sag_fb.tick_duty_q15(self.sp.duty_q7, int(self.i0[k]), int(self.i1[k]), int(self.num[k]), self.inst_us)
        corr = np.array([self.fb.correction_bam(j, duty[j]) for j in range(N_JOINTS)]) / sag_fb.BAM_PER_RAD
        q = np.clip(self.base[k] + corr, self.lo, self.hi)
        w = self.world
        present = w.servos.positions(w.servo_angles())
        for _ in range(self.sp.reads_per_tick):
            j = self.cursor
            self.cursor = (self.cursor + 1) % N_JOINTS
            ang = (np.radians((present[j] - CENTRE) / UNITS_PER_DEG) - w.zero_rad[j]) * w.dir[j]
            self.fb.read(j, sag_fb.READ_OK, int(round(ang * sag_fb.BAM_PER_RAD)))
        self.fb.sent_goals([int(round(v * sag_fb.BAM_PER_RAD)) for v in q], duty)
        self.slopes.append([v / 256.0 for v in self.fb.slope_q8])
        return w.joint_to_units(q)


@dataclass
class Record:
    """One row per servo tick (walk time t: 0 = the first instant; negative while settling)."""
    t: list = field(default_factory=list)
    hip: list = field(default_factory=list)
    rpy: list = field(default_factory=list)
    com: list = field(default_factory=list)
    cop: list = field(default_factory=list)
    sole: list = field(default_factory=list)          # (2, 3) sole points
    sole_low: list = field(default_factory=list)      # (2,) lowest corner height of each sole
    sole_poly: list = field(default_factory=list)     # (2, 4, 2) floor projection of each sole's corners
    sole_n: list = field(default_factory=list)        # (2,) normal force
    torque: list = field(default_factory=list)        # (10,) N m
    deflection: list = field(default_factory=list)    # (10,) rad: goal angle minus joint angle
    other: list = field(default_factory=list)

    def arrays(self) -> dict:
        return {k: np.array(v) for k, v in self.__dict__.items()}


def _corners(robot=ROBOT) -> np.ndarray:
    L, W = robot.sole_length_mm / 2, robot.sole_width_mm / 2
    # in frame 9: y lateral, z forward (x is the sole normal, pointing down)
    return np.array([[0.0, -W, -L], [0.0, W, -L], [0.0, W, L], [0.0, -W, L]])


_CORNERS = _corners()


def _sample(world: World, rec: Record, t: float, cop) -> None:
    """One tick's row: the state at the start of the tick's last step (MuJoCo's derived quantities),
    the CoP of the floor reaction averaged over the tick (World.floor_cop), the soles' normal forces
    at that state."""
    hip, rpy = world.torso_pose()
    c = world.contacts()
    p, r = world.sole_poses()
    corners = p[:, None, :] + np.einsum("sij,cj->sci", r, _CORNERS)
    rec.t.append(t)
    rec.hip.append(hip.copy())
    rec.rpy.append(rpy)
    rec.com.append(world.com().copy())
    rec.cop.append(cop if cop is not None else np.array([np.nan, np.nan]))
    rec.sole.append(p)
    rec.sole_low.append(corners[:, :, 2].min(axis=1))
    rec.sole_poly.append(corners[:, :, :2])
    rec.sole_n.append(c["sole_n"].copy())
    rec.torque.append(world.joint_torques())
    goal = (world.servos.goal - CENTRE) / UNITS_PER_DEG                      # servo angle of the goal, deg
    rec.deflection.append((np.radians(goal) - world.zero_rad) * world.dir - world.joint_angles())
    rec.other.append(c["other_contact"])


def fallen(rec: Record, hip0_z: float) -> bool:
    """The last sample is a fall: torso tilted past 45 deg, hip below half its height, or something
    but a sole on the floor."""
    rpy = rec.rpy[-1]
    return bool(max(abs(rpy[0]), abs(rpy[1])) > np.radians(FALL_TILT_DEG) or rec.hip[-1][2] < 0.5 * hip0_z
                or rec.other[-1])


@dataclass
class Playback:
    traj: Trajectory
    variant: Variant
    rec: dict
    fell_at_s: float | None
    frames: list
    physics_steps: int
    loop_s: float = 0.0       # wall time of the playback loop (benchmark only; no figure depends on it)
    loop_cpu_s: float = 0.0   # this process's CPU time over the loop (benchmark only)
    sag_slopes: np.ndarray | None = None   # sag feedback: each tick's estimated slope per leg (units)
    sag_counts: tuple | None = None        # and the samples fitted / not usable


def play(traj: Trajectory, variant: Variant | None = None, frames_every_s: float | None = None,
         settle_s: float = SETTLE_S, end_s: float = END_S, stop_on_fall: bool = True,
         render_size=(320, 240)) -> Playback:
    """Play a trajectory in a fresh World; frames: RGB arrays every frames_every_s (None: no video)."""
    w = World(variant=variant)
    fbk = Feedback(traj, w) if traj.sag is not None and traj.sag.gain_pct > 0 else None
    goals = tick_goals(traj, w) if fbk is None else None
    n_goals = len(goals) if fbk is None else len(fbk)
    w.reset_standing(traj.q[0], hip_xy=traj.hip[0][:2])
    w.set_goals(goals[0] if fbk is None else w.joint_to_units(fbk.base[0]))
    steps_per_tick = int(round(TICK_S / w.timestep_s))
    renderer = cam = None
    frames = []
    if frames_every_s:
        import mujoco
        renderer = mujoco.Renderer(w.model, render_size[1], render_size[0])
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        cam.trackbodyid = w.model.body("torso").id
        cam.distance, cam.azimuth, cam.elevation = 0.75, 135.0, -15.0
        frame_ticks = max(1, int(round(frames_every_s / TICK_S)))
    rec = Record()
    hip0_z = w.torso_pose()[0][2]
    n_settle = int(round(settle_s / TICK_S))
    n_end = int(round(end_s / TICK_S))
    fell = None
    total = n_settle + n_goals + n_end
    import time
    t_wall, t_cpu = time.perf_counter(), time.process_time()
    w.step(1)                       # derived quantities of the start state
    prev = w.momentum()
    if w.variant.push is not None:  # the push at its walk time: the walk's first goals go out n_settle ticks from now
        from marcha.physics.disturb import push_time_s
        ps = w.variant.push
        w.push(ps.dv_m_s, ps.angle_deg, ps.duration_s, at_s=w.time_s + n_settle * TICK_S + push_time_s(ps, traj.ref.params))
    for k in range(total):
        t = (k - n_settle) * TICK_S
        if n_settle <= k < n_settle + n_goals:
            w.set_goals(goals[k - n_settle] if fbk is None else fbk.goals(k - n_settle))
        w.step(steps_per_tick)
        snap = w.momentum()
        _sample(w, rec, t + TICK_S, w.floor_cop(prev, snap)[0])
        prev = snap
        if renderer is not None and k % frame_ticks == 0:
            renderer.update_scene(w.data, cam)
            frames.append(renderer.render().copy())
        if fell is None and fallen(rec, hip0_z):
            fell = t + TICK_S
            if stop_on_fall:
                break
    loop_s, loop_cpu_s = time.perf_counter() - t_wall, time.process_time() - t_cpu
    if renderer is not None:
        renderer.close()
    pb = Playback(traj, w.variant, rec.arrays(), fell, frames, w.steps, loop_s, loop_cpu_s)
    if fbk is not None:
        pb.sag_slopes = np.array(fbk.slopes)
        pb.sag_counts = (fbk.fb.accepted, fbk.fb.rejected)
    return pb
