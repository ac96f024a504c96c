"""The played-consistent hip: a deterministic preview correction of the cart-table hip reference
by the multi-body ZMP of the poses it produces (docs/optimizer.md "Played-consistent hip").

The cart-table hip (marcha.gait.reference.cart_table_hip) is the CoM trajectory whose one-mass
ZMP is the ZMP reference, taking the hip for the CoM. The poses the robot plays (legs placed on
their feet by IK at that hip) have another CoM and moving legs, so their multi-body ZMP misses the
reference (about 12 mm mean on the default walk). The correction (Kajita's preview idea, done on
the whole walk):

1. IK poses at the current hip (marcha.optimize.ga.ik_legs, sole level, on the reference feet);
2. their multi-body ZMP at instant resolution, the same formula as marcha.optimize.played
   (point masses at the link centres, accelerations by the central second difference over the
   instant period, the first and last pose held before and after the walk);
3. the error e = ZMP_mb - ZMP_ref; the hip correction dc is the cart-table solution for -e
   (cart_table_hip of rest_plan(-e): the same r^|k| convolution and end terms as the hip
   reference, with the rest shifts so that the correction too starts and ends at rest);
4. hip x, y += dc; repeat ``iterations`` times.

Only hip x, y change (their velocity and acceleration are the corrected trajectory's central
differences); feet, ZMP reference, polygons and joint references stay.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from marcha.gait import reference as gait
from marcha.model import kinematics as kin
from marcha.model.robot import ROBOT, Robot
from marcha.optimize import ga as op
from marcha.optimize.played import multibody_zmp


def ik_walk(hip: np.ndarray, feet: np.ndarray) -> np.ndarray:
    """Joints (n, 10) rad (right q1..q5, left q1..q5) of the leg IK (op.ik_legs: sole level, joint
    limits) for hips (n, 3) and feet (n, 2, 3)."""
    return np.array([np.concatenate([a[0] for a in op.ik_legs(h, f)]) for h, f in zip(hip, feet)])


def link_centres_walk(q: np.ndarray, hip: np.ndarray, robot: Robot = ROBOT) -> np.ndarray:
    """Link centres (n, 11, 3) mm of a walk of poses."""
    return np.array([kin.link_centres(qi[:5], qi[5:], h, robot) for qi, h in zip(q, hip)])


def instant_zmp(ref: gait.GaitRef, q: np.ndarray, hip: np.ndarray, robot: Robot = ROBOT) -> np.ndarray:
    """Multi-body ZMP (n, 2) mm of poses (n, 10) at hips (n, 3), one per instant (played's formula at
    the instant period)."""
    return multibody_zmp(link_centres_walk(q, hip, robot), kin.link_masses(robot),
                         gait.sample_period(ref.params), robot.g_mm_s2)


def correction(ref: gait.GaitRef, err: np.ndarray, robot: Robot = ROBOT) -> np.ndarray:
    """Hip x, y correction (n, 2) mm for a multi-body ZMP error ``err`` (n, 2): the cart-table
    trajectory of -err with the rest shifts (it starts and ends at rest)."""
    c, _, _ = gait.cart_table_hip(ref.params, gait.rest_plan(ref.params, -np.asarray(err, dtype=float), robot), robot)
    return c


def with_hip(ref: gait.GaitRef, hip: np.ndarray) -> gait.GaitRef:
    """ref with hip x, y replaced; velocity and acceleration x, y the central differences of the new
    hip (one-sided velocity and the held pose's acceleration at the ends), z untouched."""
    dt = gait.sample_period(ref.params)
    h = np.asarray(hip, dtype=float)
    vel, acc = ref.hip_vel.copy(), ref.hip_acc.copy()
    x = np.concatenate([h[:1], h, h[-1:]], 0)[:, :2]
    acc[:, :2] = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / (dt * dt)
    vel[1:-1, :2] = (h[2:, :2] - h[:-2, :2]) / (2.0 * dt)
    vel[0, :2], vel[-1, :2] = (h[1, :2] - h[0, :2]) / dt, (h[-1, :2] - h[-2, :2]) / dt
    out = replace(ref, hip=np.array(h), hip_vel=vel, hip_acc=acc)
    return out


def corrected_reference(ref: gait.GaitRef, iterations: int, robot: Robot = ROBOT) -> gait.GaitRef:
    """The gait reference with the played-consistent hip after ``iterations`` corrections (0: ref)."""
    hip = ref.hip.copy()
    for _ in range(iterations):
        q = ik_walk(hip, ref.foot)
        e = instant_zmp(ref, q, hip, robot) - ref.zmp
        hip = hip.copy()
        hip[:, :2] += correction(ref, e, robot)
    return with_hip(ref, hip) if iterations else ref


def com_targets(ref: gait.GaitRef, robot: Robot = ROBOT) -> np.ndarray:
    """CoM (n, 3) mm of the IK poses at ref's hip: the target of the CoM-tracking fitness."""
    q = ik_walk(ref.hip, ref.foot)
    m = kin.link_masses(robot)
    c = link_centres_walk(q, ref.hip, robot)
    return (m[None, :, None] * c).sum(1) / m.sum()


def gait_refs(ps, ref: gait.GaitRef | None = None, robot: Robot = ROBOT):
    """(gait reference, per-instant GA references) of a ParamSet: the reference hip corrected
    ``[ga] correct`` times, and with ``[ga] fitness = 1`` each instant's CoM target (com_targets)."""
    ref = gait.reference(ps.gait) if ref is None else ref
    ref = corrected_reference(ref, ps.ga.correct, robot)
    refs = op.refs_from_gait(ref)
    if ps.ga.fitness == 1:
        for r, c in zip(refs, com_targets(ref, robot)):
            r.com_target = c
    return ref, refs
