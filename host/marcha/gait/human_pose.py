"""The mapped human pose at the reference hip: its CoM and cart-table ZMP (the baseline, the
unoptimized pose the optimizer starts from) and the fit of the joint map's coefficients that puts
its soles on the reference feet (an offline tool: its result is the default in data/params.toml).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from marcha.gait.human import human_angles, map_joints
from marcha.gait.params import GaitParams
from marcha.gait.polygon import inside_polygon
from marcha.gait.reference import GaitRef, reference
from marcha.model import kinematics as model
from marcha.model.robot import ROBOT, Robot


@dataclass
class Baseline:
    com: np.ndarray          # (n, 3) mm
    zmp: np.ndarray          # (n, 2) mm, cart-table with the hip reference acceleration
    error: np.ndarray        # (n,) |zmp - zmp_ref|, mm
    inside: np.ndarray       # (n,) bool: zmp inside the support polygon
    sole: np.ndarray         # (n, 2, 3) sole points of the pose, mm

    @property
    def mean_mm(self) -> float:
        return float(self.error.mean())

    @property
    def max_mm(self) -> float:
        return float(self.error.max())

    @property
    def inside_share(self) -> float:
        return float(self.inside.mean())


def baseline(ref: GaitRef, robot: Robot = ROBOT, form: str = "corrected") -> Baseline:
    """The unoptimized pose: human-reference joints at the reference hip; its CoM and cart-table ZMP
    (spec 1.3, CoM acceleration = the hip reference acceleration)."""
    n = len(ref)
    com = np.empty((n, 3))
    zmp = np.empty((n, 2))
    sole = np.empty((n, 2, 3))
    for i in range(n):
        com[i] = model.com(ref.q_right[i], ref.q_left[i], ref.hip[i], robot)
        zmp[i] = model.zmp_cart_table(com[i], ref.hip_acc[i], robot.g_mm_s2, form)
        sole[i, 0] = model.sole_point(model.RIGHT, ref.q_right[i], ref.hip[i], robot)
        sole[i, 1] = model.sole_point(model.LEFT, ref.q_left[i], ref.hip[i], robot)
    err = np.linalg.norm(zmp - ref.zmp, axis=1)
    inside = np.array([inside_polygon(zmp[i], ref.poly[i]) for i in range(n)])
    return Baseline(com, zmp, err, inside, sole)


# ---------------------------------------------------------------- choosing the joint map
MAP_FIELDS = ("map_scale_q1", "map_offset_q1", "map_scale_q2", "map_offset_q2",
              "map_scale_q3", "map_offset_q3", "map_scale_q4", "map_offset_q4")


def map_residuals(p: GaitParams, ref: GaitRef | None = None, tilt_lever_mm: float = 50.0,
                  robot: Robot = ROBOT) -> np.ndarray:
    """Residuals of the joint map over the walk's steady steps: sole-point distance to the reference
    foot (x, y, z, mm) and sole pitch (q2 + q3 + q4, as mm at the sole's half length)."""
    ref = ref if ref is not None else reference(p, robot)
    steady = (ref.step >= 1) & (ref.step <= ref.params.k - 2)
    idx = np.nonzero(steady)[0]
    res = []
    for side, q in ((model.RIGHT, map_joints(human_angles(ref.phase_human[idx, 0]), p, model.RIGHT)),
                    (model.LEFT, map_joints(human_angles(ref.phase_human[idx, 1]), p, model.LEFT))):
        for k_, i in enumerate(idx):
            s = model.sole_point(side, q[k_], ref.hip[i], robot)
            res.extend(s - ref.foot[i, side])
            res.append(tilt_lever_mm * (q[k_][1] + q[k_][2] + q[k_][3]))
        # joint limits (right-leg signs; the left leg's angles are negated): 10 mm per degree beyond
        qr = np.degrees(q[:, :4] if side == model.RIGHT else -q[:, :4])
        over = np.maximum(qr - robot.joint_max_deg[:4], 0.0) + np.maximum(robot.joint_min_deg[:4] - qr, 0.0)
        res.extend(10.0 * over.ravel())
    return np.array(res)


def fit_joint_map(p: GaitParams, iterations: int = 12, robot: Robot = ROBOT) -> GaitParams:
    """Least-squares (Gauss-Newton, numeric Jacobian) fit of the 8 map coefficients so the mapped
    human pose at the reference hip puts the soles on the reference feet, flat. Offline tool: the
    result, rounded to 0.001, is the default in data/params.toml (docs/gait.md)."""
    ref = reference(p, robot)
    x = np.array([getattr(p, f) for f in MAP_FIELDS], dtype=float)

    def resid(v):
        return map_residuals(p.replace(**dict(zip(MAP_FIELDS, v))), ref, robot=robot)

    for _ in range(iterations):
        r0 = resid(x)
        jac = np.empty((len(r0), len(x)))
        for c in range(len(x)):
            h = 1e-4 if c % 2 == 0 else 1e-3
            xp = x.copy()
            xp[c] += h
            jac[:, c] = (resid(xp) - r0) / h
        step = np.linalg.lstsq(jac, -r0, rcond=None)[0]
        x = x + step
        if np.max(np.abs(step)) < 1e-6:
            break
    return p.replace(**{f: float(round(v, 3)) for f, v in zip(MAP_FIELDS, x)})
