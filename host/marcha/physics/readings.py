"""What a World reads out of MuJoCo's state: the robot's pose (torso, soles, CoM), the floor's
contacts and their forces (now, averaged over steps, and from the momentum's change), the sensors'
raw readings (marcha.physics.sensors turns them into the parts' registers and counts).

``Readings`` is a part of marcha.physics.world.World: its methods read the model, the data and the
ids and buffers World's constructor sets (bodies, sites, sensor addresses, the ground's geoms).
"""
from __future__ import annotations

import numpy as np


def cross3(a, b) -> np.ndarray:
    """a x b of two 3-vectors (np.cross costs tens of microseconds on 3 elements)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def rpy_of(r: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (rad) of a rotation matrix, R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return np.array([np.arctan2(r[2, 1], r[2, 2]), np.arcsin(np.clip(-r[2, 0], -1.0, 1.0)),
                     np.arctan2(r[1, 0], r[0, 0])])


class Readings:
    """The World's read-outs (see the module's doc)."""

    # ---------------------------------------------------------------- state for the metrics
    def torso_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(hip frame C position, mm; roll, pitch, yaw, rad) of the torso."""
        b = self.data.body(self._torso_body)
        return b.xpos * 1000.0, rpy_of(b.xmat.reshape(3, 3))

    def torso_rotation(self) -> np.ndarray:
        return self.data.body(self._torso_body).xmat.reshape(3, 3).copy()

    def sole_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """(sole points (2, 3) mm, sole frames (2, 3, 3)) right, left (frame 9 of marcha.model.kinematics)."""
        p = np.array([self.data.site_xpos[s] for s in self._sole_sites]) * 1000.0
        r = np.array([self.data.site_xmat[s].reshape(3, 3) for s in self._sole_sites])
        return p, r

    def com(self) -> np.ndarray:
        """Robot centre of mass, mm."""
        return self.data.subtree_com[self._torso_body] * 1000.0

    def total_mass_kg(self) -> float:
        return float(self.model.body_subtreemass[self._torso_body])

    # ---------------------------------------------------------------- floor force averaged over steps
    def _accumulate(self) -> None:
        d = self.data
        self._avg[0] += 1.0
        n = d.ncon
        if not n:
            return
        c = d.contact
        adr = c.efc_address
        a0 = adr[0]
        if adr[-1] - a0 == 4 * (n - 1):      # the contacts' rows are one block (always, so far)
            fn = d.efc_force[a0:a0 + 4 * n].reshape(n, 4).sum(1)
        else:
            fn = d.efc_force[adr[:, None] + self._edges].sum(1)
        g = self._robot_geoms(c.geom)                        # the robot's geom of each contact
        acc = self._avg
        acc[1:3] += fn @ c.pos[:, :2]
        acc[3] += fn.sum()
        acc[4] += fn[g == self._sole_ids[0]].sum()
        acc[5] += fn[g == self._sole_ids[1]].sum()

    def _robot_geoms(self, pairs: np.ndarray) -> np.ndarray:
        """The robot's geom of each contact (n, 2) geom pairs: every contact is between the ground
        (the floor and its bumps) and the robot."""
        if self._flat:
            return pairs[:, 0] + pairs[:, 1] - self._floor
        return np.where(self._ground[pairs[:, 0]], pairs[:, 1], pairs[:, 0])

    def begin_average(self) -> None:
        """Start averaging the floor's normal force, its moment and each sole's force over the steps
        that follow, from the contact forces (slow: a check of floor_cop, which is cheap and exact);
        read with end_average()."""
        self._avg = np.zeros(6)

    def end_average(self) -> dict:
        """Mean over the steps since begin_average(): CoP (mm, None without load), normal force (N),
        per sole (2,); the averaging stops."""
        a, self._avg = self._avg, None
        n = max(a[0], 1.0)
        fz = a[3] / n
        cop = a[1:3] / n / fz * 1000.0 if fz > 1e-9 else None
        return {"cop_mm": cop, "normal_n": fz, "sole_n": a[4:6] / n}

    # ---------------------------------------------------------------- floor wrench from the momentum
    def momentum(self) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        """(step, linear momentum P (kg m/s), angular momentum L about the world origin (kg m^2/s),
        CoM (m)) of the state at the start of the last step (MuJoCo's derived quantities)."""
        m, d = self.model, self.data
        self._mj.mj_subtreeVel(m, d)
        b = self._torso_body
        mass = m.body_subtreemass[b]
        c = d.subtree_com[b].copy()
        p = mass * d.subtree_linvel[b]
        return self._steps, p, d.subtree_angmom[b] + cross3(c, p), c

    def floor_cop(self, before, after) -> tuple[np.ndarray | None, float]:
        """Mean floor reaction between two momentum() snapshots: (CoP on the floor (x, y mm), mean
        normal force N). Exact for the impulses of the steps between them: the floor is the only
        external contact, so its force is dP/dt - m g and its moment about the origin dL/dt - c x m g
        (c: the mean of the two CoMs)."""
        n0, p0, l0, c0 = before
        n1, p1, l1, c1 = after
        dt = (n1 - n0) * self.timestep_s
        if dt <= 0:
            return None, 0.0
        mass = self.model.body_subtreemass[self._torso_body]
        mg = mass * self.model.opt.gravity
        f = (p1 - p0) / dt - mg
        mom = (l1 - l0) / dt - cross3(0.5 * (c0 + c1), mg)
        if f[2] <= 1e-6:
            return None, float(max(f[2], 0.0))
        return np.array([-mom[1] / f[2], mom[0] / f[2]]) * 1000.0, float(f[2])

    # ---------------------------------------------------------------- sensors (marcha.physics.sensors)
    def sensor(self, name: str) -> np.ndarray:
        """A MuJoCo sensor's reading of the last step (model.SENSORS: imu_gyro rad/s and imu_accel m/s^2
        in the chip's axes, torso_gyro rad/s in the torso frame, com m, com_vel m/s)."""
        a, n = self._sensor_adr[name]
        return self.data.sensordata[a:a + n]

    def imu_rotation(self) -> np.ndarray:
        """The IMU site's frame (the chip's axes) in world coordinates."""
        return self.data.site_xmat[self._imu_site].reshape(3, 3)

    def foot_loads(self) -> tuple[np.ndarray, list]:
        """Each sole's contact now: normal force (N, (2,)) and CoP on the floor (x, y mm, None without
        load), right then left, from the contacts of the last step."""
        return self._sole_contacts()

    def cell_loads(self) -> np.ndarray:
        """The normal force (N) on each FSR cell (robot.toml [soles], channel order: right cells 0..3,
        then left): MuJoCo's touch sensors on the cells' sites, each the sum of the normal forces of the
        sole contacts inside its site (a box around the cell reaching half way to its neighbours). The
        sole box meets the floor at its four lower corners, where the cells are, so the cells' forces
        sum to the sole's and their CoP is the contacts' CoP (the contact points' offsets from the
        cells' centres aside: zero on a level sole)."""
        a = self._touch_adr
        return self.data.sensordata[a:a + 8]

    def _sole_contacts(self):
        if self._contacts_at == self._steps:
            return self._contacts
        d = self.data
        n = d.ncon
        if not n:
            out = (np.zeros(2), [None, None])
        else:
            c = d.contact
            adr = c.efc_address
            a0 = int(adr[0])
            if adr[-1] - a0 == 4 * (n - 1):      # the contacts' rows are one block (always, so far)
                fn = d.efc_force[a0:a0 + 4 * n].reshape(n, 4).sum(1)
            else:
                fn = d.efc_force[adr[:, None] + self._edges].sum(1)
            g = self._robot_geoms(c.geom).tolist()               # every contact is with the ground
            pos = c.pos[:, :2].tolist()
            fl = fn.tolist()
            r, l = self._sole_id_r, self._sole_id_l
            acc = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]         # per foot: sum f, sum f x, sum f y
            for i in range(n):
                k = 0 if g[i] == r else 1 if g[i] == l else -1
                if k >= 0:
                    a, f = acc[k], fl[i]
                    a[0] += f
                    a[1] += f * pos[i][0]
                    a[2] += f * pos[i][1]
            cops = [None if a[0] <= 1e-9 else np.array([a[1] / a[0] * 1000.0, a[2] / a[0] * 1000.0]) for a in acc]
            out = (np.array([acc[0][0], acc[1][0]]), cops)
        self._contacts, self._contacts_at = out, self._steps
        return out

    def cop_in_sole(self, cops_mm) -> list:
        """Floor points (x, y mm, per foot, or None) in each sole frame (mm: x forward along the foot,
        y left; origin the sole point): the floor point's offset from the sole point along the sole
        frame's x and y axes (frame 9's z and y)."""
        out = []
        for k, p in enumerate(cops_mm):
            if p is None:
                out.append(None)
                continue
            s = self._sole_sites[k]
            o = self.data.site_xpos[s]
            r = self.data.site_xmat[s].reshape(3, 3)
            d = np.array([p[0] / 1000.0 - o[0], p[1] / 1000.0 - o[1], -o[2]])
            out.append(np.array([d @ r[:, 2], d @ r[:, 1]]) * 1000.0)
        return out

    def contacts(self) -> dict:
        """Floor contact now: CoP (x, y mm, None without contact), total normal force (N), normal force
        per sole (2,), and whether anything but a sole touches the floor."""
        d = self.data
        n = d.ncon
        if not n:
            return {"cop_mm": None, "normal_n": 0.0, "sole_n": np.zeros(2), "other_contact": False}
        c = d.contact
        adr = c.efc_address
        fn = d.efc_force[adr[:, None] + self._edges].sum(1)      # pyramidal edges: their sum is the normal
        g = self._robot_geoms(c.geom)                            # every contact is with the ground
        fz = float(fn.sum())
        right, left = g == self._sole_ids[0], g == self._sole_ids[1]
        cop = (fn @ c.pos[:, :2]) / fz * 1000.0 if fz > 1e-9 else None
        return {"cop_mm": cop, "normal_n": fz, "sole_n": np.array([fn[right].sum(), fn[left].sum()]),
                "other_contact": bool((~(right | left)).any())}
