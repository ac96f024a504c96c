"""The physics world: the Bioloid GP in MuJoCo with ten simulated AX-18A servos.

The API below is what the SITL's lockstep bridge and `marcha physics` drive; keep it stable.
Joint index ``j = 0..9`` is the firmware's joint order (lib/dynamixel's joint map): right leg
q1..q5 (servo IDs 9, 11, 13, 15, 17), then left leg q1..q5 (IDs 10, 12, 14, 16, 18). Joint angles
are marcha.model.kinematics' (spec signs, radians); a servo's own angle is ``dir * q + zero_offset`` and its
position ``512 + servo angle * 1023 / 300 deg`` (robot.toml [servos], docs/dynamixel.md).

Everything is deterministic: the same calls give the same state bit for bit (no clock, no
randomness; time is the step count times the time step).
"""
from __future__ import annotations

import numpy as np

from marcha.model import kinematics as kin
from marcha.model.robot import ROBOT, Robot
from marcha.physics import model as pmodel
from marcha.physics.disturb import PUSH_S, bump_layout, gravity_vector, push_force_n
from marcha.physics.readings import Readings, cross3
from marcha.physics.servo import CENTRE, UNITS_PER_DEG, ServoBank, load_servo_params
from marcha.physics.variant import Variant

N_JOINTS = 10
SOLE_GEOMS = ("r_sole", "l_sole")


class World(Readings):
    """The Bioloid GP in MuJoCo behind ten simulated AX-18A servos (see the module's doc); its
    read-outs (pose, contacts, floor forces, sensors) are marcha.physics.readings'."""

    def __init__(self, robot: Robot | None = None, variant: Variant | None = None, timestep_s: float = 0.001,
                 feet_origin_mm: tuple[float, float] | None = None):
        import mujoco
        self._mj = mujoco
        self.robot = robot or ROBOT
        self.variant = (variant or Variant()).check()
        if not 1e-5 <= timestep_s <= 0.01:
            raise ValueError(f"timestep_s = {timestep_s} outside 1e-05..0.01")
        self.timestep_s = float(timestep_s)
        self.servo_params = load_servo_params()
        v = self.variant
        self.bumps = bump_layout(float(v.bumps_mm), int(v.bumps_seed), v.bumps_shape) if v.bumps_mm > 0 else []
        grav = None if v.slope_deg == 0 and v.cross_slope_deg == 0 else \
            gravity_vector(self.robot.g_mm_s2 / 1000.0, v.slope_deg, v.cross_slope_deg)
        self.model, self.data = pmodel.build(self.robot, friction=v.friction, link_mass_scale=v.link_mass_scale,
                                             torso_mass_scale=v.torso_mass_scale, timestep_s=self.timestep_s,
                                             gravity=grav, bumps=self.bumps, armature_scale=v.rotor_inertia_scale)
        m = self.model
        names = [f"{s}_{q}" for s in pmodel.SIDE_NAMES for q in pmodel.JOINT_NAMES]
        self.qadr = np.array([m.joint(n).qposadr[0] for n in names])
        self.vadr = np.array([m.joint(n).dofadr[0] for n in names])
        assert (np.diff(self.qadr) == 1).all() and (np.diff(self.vadr) == 1).all()
        self._q0, self._v0 = int(self.qadr[0]), int(self.vadr[0])
        r = self.robot
        self.ids = np.array(r.right_ids + r.left_ids)
        self.dir = np.array(r.right_dir + r.left_dir, dtype=float)
        self.zero_rad = np.radians(np.array(r.right_zero_offset_deg + r.left_zero_offset_deg, dtype=float))
        self.servos = ServoBank(self.servo_params, N_JOINTS, v.slope_factor)
        if v.compliance is not None:
            self.set_compliance(*v.compliance)
        self._identity_map = bool((self.dir == 1.0).all() and (self.zero_rad == 0.0).all())
        lo = np.concatenate([pmodel.joint_limits_rad(s, self.robot)[0] for s in kin.SIDES]) - np.radians(10.0)
        hi = np.concatenate([pmodel.joint_limits_rad(s, self.robot)[1] for s in kin.SIDES]) + np.radians(10.0)
        ends = np.degrees(np.stack([self.dir * lo, self.dir * hi]) + self.zero_rad) * UNITS_PER_DEG + CENTRE
        self.servos.clip_positions = bool(ends.min() < 0.0 or ends.max() > 1023.0)
        self._latency_steps = int(round(v.latency_s / self.timestep_s))
        self._pending: list[tuple[int, int, int]] = []     # (due step, j, goal unit)
        self._gidx_base = np.arange(N_JOINTS) * 2047.0 + 1023.0     # ServoBank's table rows
        self._steps = 0
        self._tau_duty = np.zeros(N_JOINTS)
        self._damping_on = None
        self._floor = m.geom("floor").id
        # the ground: the floor plane and its bumps (every contact is between the ground and the robot)
        self._ground = np.zeros(m.ngeom, dtype=bool)
        self._ground[[self._floor] + [m.geom(f"bump{i}").id for i in range(len(self.bumps))]] = True
        self._flat = not self.bumps
        self._push_force = None          # (force (3,) N, steps left) of a push acting now
        self._push_due: list[tuple[int, np.ndarray, int]] = []   # (start step, force, steps) pushes to come
        self.pushes: list[dict] = []     # every push applied: start time, force, impulse
        # reset_standing without hip_xy: the soles' midpoint at this floor point (None: the hip at the origin)
        self.feet_origin_mm = None if feet_origin_mm is None else (float(feet_origin_mm[0]), float(feet_origin_mm[1]))
        self._sole_ids = np.array([m.geom(n).id for n in SOLE_GEOMS])
        self._torso_body = m.body("torso").id
        self._sole_sites = [m.site(n).id for n in SOLE_GEOMS]
        self._f6 = np.zeros(6)
        self._avg = None
        self._edges = np.arange(4)      # pyramidal cone, condim 3: the normal force is the sum of 4 edges
        self._sensor_adr = {n: (int(m.sensor(n).adr[0]), int(m.sensor(n).dim[0])) for n, _ in pmodel.SENSORS}
        self._imu_site = m.site("imu").id
        self._touch_adr = int(m.sensor("r_cell0").adr[0])
        assert [m.sensor(nm).adr[0] - self._touch_adr for nm in pmodel.cell_sites()] == list(range(8))
        self._sole_id_r, self._sole_id_l = int(self._sole_ids[0]), int(self._sole_ids[1])
        self._contacts, self._contacts_at = None, -1
        self.reset_standing()

    # ---------------------------------------------------------------- the servo bus side
    @property
    def time_s(self) -> float:
        return self._steps * self.timestep_s

    @property
    def steps(self) -> int:
        return self._steps

    def _check_j(self, j: int) -> int:
        if not 0 <= int(j) < N_JOINTS:
            raise ValueError(f"joint index j = {j}: outside 0..9")
        return int(j)

    def set_goal(self, j: int, goal_unit: int) -> None:
        """Goal position of joint j's servo (AX units 0..1023, 512 = centre); turns its torque on."""
        j = self._check_j(j)
        if not 0 <= int(goal_unit) <= 1023:
            raise ValueError(f"goal_unit = {goal_unit}: outside 0..1023")
        if self._latency_steps:
            self._pending.append((self._steps + self._latency_steps, j, int(goal_unit)))
        else:
            self.servos.set_goal(j, int(goal_unit))

    def set_goals(self, goal_units) -> None:
        """All ten goals at once (a SYNC_WRITE), in joint order; as set_goal for each."""
        g = np.asarray(goal_units)
        if g.shape != (N_JOINTS,) or g.min() < 0 or g.max() > 1023:
            raise ValueError(f"goal_units: ten units 0..1023 expected, got {goal_units!r}")
        if self._latency_steps:
            due = self._steps + self._latency_steps
            self._pending.extend((due, j, int(v)) for j, v in enumerate(g))
            return
        sv = self.servos
        if sv._on.all():
            sv.goal[:] = g
            sv._gidx[:] = self._gidx_base + g
        else:
            for j, v in enumerate(g):
                sv.set_goal(j, int(v))

    def set_register(self, j: int, name: str, value: int) -> None:
        """An AX RAM register of joint j's servo, in control-table units (servo.REGISTERS)."""
        self.servos.set_register(self._check_j(j), name, int(value))

    def set_compliance(self, margin: int, slope: int, punch: int) -> None:
        """Every servo's compliance registers, as the firmware's torque-on writes them: margin to 26/27,
        slope to 28/29, punch to 48 (AX control-table units)."""
        for j in range(N_JOINTS):
            for name, value in (("cw_compliance_margin", margin), ("ccw_compliance_margin", margin),
                                ("cw_compliance_slope", slope), ("ccw_compliance_slope", slope), ("punch", punch)):
                self.servos.set_register(j, name, int(value))

    def servo_angles(self) -> np.ndarray:
        """Each servo's own output angle (rad): dir * q + zero offset."""
        return self.dir * self.data.qpos[self._q0:self._q0 + N_JOINTS] + self.zero_rad

    def _apply_damping(self) -> None:
        if self._damping_on != self.servos.version:
            self.model.dof_damping[self._v0:self._v0 + N_JOINTS] = self.servos.damping()
            self._damping_on = self.servos.version

    def step(self, n: int = 1) -> None:
        """n physics steps: each one the servos' control law at the present angles, then MuJoCo."""
        mj, m, d, sv = self._mj, self.model, self.data, self.servos
        q = d.qpos[self._q0:self._q0 + N_JOINTS]          # views: read each step without a copy
        ctrl = d.ctrl
        ident = self._identity_map
        dt = self.timestep_s
        for _ in range(int(n)):
            if self._pending:
                while self._pending and self._pending[0][0] <= self._steps:
                    _, j, g = self._pending.pop(0)
                    sv.set_goal(j, g)
            if self._damping_on != sv.version:
                self._apply_damping()
            if ident:
                tau = sv.torque(q, dt)
                ctrl[:] = tau
            else:
                tau = sv.torque(self.dir * q + self.zero_rad, dt)
                ctrl[:] = self.dir * tau
            self._tau_duty = tau
            if self._push_due or self._push_force is not None:
                self._push_step()
            mj.mj_step(m, d)
            self._steps += 1
            if self._avg is not None:
                self._accumulate()

    # ---------------------------------------------------------------- pushes
    def push(self, dv_m_s: float, angle_deg: float, duration_s: float = PUSH_S, at_s: float | None = None) -> dict:
        """A push: a horizontal force (in the floor's plane, angle_deg from +x towards +y) on the torso at
        the hip frame's origin (the pelvis), constant for duration_s (whole steps) from time at_s (None:
        the next step), sized so that its impulse changes the whole robot's velocity by dv_m_s (force =
        total mass x dv / duration). Returns the push as recorded in World.pushes."""
        if not 0.0 <= dv_m_s <= 10.0:
            raise ValueError(f"push dv = {dv_m_s} m/s outside 0..10")
        n = int(round(duration_s / self.timestep_s))
        if n < 1:
            raise ValueError(f"push duration {duration_s} s: shorter than one {self.timestep_s} s step")
        start = self._steps if at_s is None else int(round(at_s / self.timestep_s))
        if start < self._steps:
            raise ValueError(f"push at {at_s} s: the world is already at {self.time_s:.3f} s")
        f = push_force_n(dv_m_s, self.total_mass_kg(), n * self.timestep_s)
        a = np.radians(angle_deg)
        force = np.array([f * np.cos(a), f * np.sin(a), 0.0])
        self._push_due.append((start, force, n))
        self._push_due.sort(key=lambda p: p[0])
        rec = {"start_s": start * self.timestep_s, "duration_s": n * self.timestep_s, "dv_m_s": float(dv_m_s),
               "angle_deg": float(angle_deg), "force_n": force.tolist(),
               "impulse_ns": float(f * n * self.timestep_s)}
        self.pushes.append(rec)
        return rec

    def _push_step(self) -> None:
        """Before a physics step: start a push that is due, apply the one acting (its force at the hip
        frame's origin: the force at the torso's centre of mass and the moment of its offset), end it
        after its steps."""
        d, b = self.data, self._torso_body
        if self._push_force is None and self._push_due and self._push_due[0][0] <= self._steps:
            _, force, n = self._push_due.pop(0)
            self._push_force = [force, n]
        if self._push_force is None:
            return
        force, left = self._push_force
        if left <= 0:
            d.xfrc_applied[b] = 0.0
            self._push_force = None
            if self._push_due and self._push_due[0][0] <= self._steps:
                self._push_step()
            return
        d.xfrc_applied[b, :3] = force
        d.xfrc_applied[b, 3:] = cross3(d.xpos[b] - d.xipos[b], force)
        self._push_force[1] = left - 1

    def servo_torques(self) -> np.ndarray:
        """Each servo's output torque of the last step (N m, servo sign): duty term minus back-EMF."""
        w = self.dir * self.data.qvel[self._v0:self._v0 + N_JOINTS]
        return self._tau_duty - self.servos.damping() * w

    def joint_torques(self) -> np.ndarray:
        """Motor torque on each joint (N m, joint-angle sign), as servo_torques in joint signs."""
        return self.dir * self.servo_torques()

    def servo_state(self, j: int) -> dict:
        """What the AX's status registers 36..43 would read for joint j."""
        j = self._check_j(j)
        th = self.servo_angles()
        w = self.dir * self.data.qvel[self._v0:self._v0 + N_JOINTS]
        sv = self.servos
        return {"present_position": int(sv.positions(th)[j]),
                "present_speed": int(sv.present_speed_raw(w)[j]),
                "present_load": int(sv.present_load_raw(self.servo_torques())[j]),
                "voltage_dv": int(round(self.servo_params.supply_v * 10)),
                "temperature_c": int(round(self.servo_params.temperature_c))}

    # ---------------------------------------------------------------- placing the robot
    def joint_to_units(self, q_rad) -> np.ndarray:
        """Joint angles (10,) -> servo positions, rounded to a unit as the firmware's joint map does
        (half away from zero), clamped to 0..1023 (the joint-limit clamp is the caller's)."""
        a = np.degrees(self.dir * np.asarray(q_rad, dtype=float) + self.zero_rad) * UNITS_PER_DEG
        u = np.sign(a) * np.floor(np.abs(a) + 0.5)
        return np.clip(CENTRE + u, 0, 1023).astype(np.int64)

    def reset_standing(self, pose_rad=None, hip_xy=None, yaw_rad: float = 0.0) -> None:
        """Place the robot at a pose (10 joint angles, rad; default the zero pose) with the torso
        level, the lower sole on the floor, at rest; servo goals = the pose, torque on; time 0; no push.
        hip_xy (mm): where the hip frame's origin stands; None: at the origin, or with the soles'
        midpoint at feet_origin_mm when the world has one."""
        mj, m, d = self._mj, self.model, self.data
        q = np.zeros(N_JOINTS) if pose_rad is None else np.asarray(pose_rad, dtype=float).reshape(N_JOINTS)
        for side in kin.SIDES:
            lo, hi = pmodel.joint_limits_rad(side, self.robot)
            qs = q[5 * side:5 * side + 5]
            if (qs < lo - 1e-9).any() or (qs > hi + 1e-9).any():
                raise ValueError(f"reset_standing: pose outside the joint limits ({'right' if side == 0 else 'left'} leg)")
        mj.mj_resetData(m, d)
        soles = [kin.sole_point(s, q[5 * s:5 * s + 5]) for s in kin.SIDES]
        z0 = -min(p[2] for p in soles)
        if hip_xy is None:
            if self.feet_origin_mm is None:
                hip_xy = (0.0, 0.0)
            else:
                c, s_ = np.cos(yaw_rad), np.sin(yaw_rad)
                mx, my = 0.5 * (soles[0][0] + soles[1][0]), 0.5 * (soles[0][1] + soles[1][1])
                hip_xy = (self.feet_origin_mm[0] - (c * mx - s_ * my), self.feet_origin_mm[1] - (s_ * mx + c * my))
        # the contact's equilibrium penetration: start at it, so the robot does not drop
        d.qpos[0:3] = [hip_xy[0] / 1000.0, hip_xy[1] / 1000.0, z0 / 1000.0]
        d.qpos[3:7] = [np.cos(yaw_rad / 2), 0.0, 0.0, np.sin(yaw_rad / 2)]
        d.qpos[self._q0:self._q0 + N_JOINTS] = q
        self._steps = 0
        self._pending.clear()
        self._push_due.clear()
        self._push_force = None
        self.pushes = []
        for j, g in enumerate(self.joint_to_units(q)):
            self.servos.reg["torque_enable"][j] = 1
            self.servos.goal[j] = int(g)
        self.servos._refresh()      # the goals' table index too
        self.servos.reset_state(self.servo_angles())
        self._damping_on = None
        self._apply_damping()
        self.forward()

    def forward(self) -> None:
        """MuJoCo's forward pass on the state as it is (after placing the robot by hand): derived
        quantities, contacts and sensors of this state, without a step."""
        self._mj.mj_forward(self.model, self.data)
        self._contacts_at = -1

    # ---------------------------------------------------------------- the joints
    def joint_angles(self) -> np.ndarray:
        return self.data.qpos[self._q0:self._q0 + N_JOINTS].copy()
