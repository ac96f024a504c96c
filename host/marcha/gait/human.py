"""The human joint references of the gait (spec 1.1): Schwartz et al. 2008's free-speed mean
angles (data/human_gait_schwartz2008_free.csv) read and checked, interpolated at a gait phase, and
mapped to robot joint angles by the parameters' joint map (scale and offset per joint).
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from importlib import resources

import numpy as np

from marcha.gait.params import GaitParams
from marcha.model import kinematics as model

HUMAN_CSV = "data/human_gait_schwartz2008_free.csv"
# human columns in robot joint order q1..q4 and the sign of 1.1 (right leg; the left leg negates)
HUMAN_JOINTS = ("hip_adduction", "hip_flexion", "knee_flexion", "ankle_dorsiflexion")
JOINT_SIGN = (1.0, 1.0, -1.0, 1.0)


@dataclass(frozen=True)
class HumanGait:
    percent: np.ndarray            # (51,) 0..100 in 2 % steps
    mean_deg: np.ndarray           # (51, 4) in HUMAN_JOINTS order
    sd_deg: np.ndarray
    provenance: tuple[str, ...]    # the CSV's comment header


def load_human(text: str | None = None) -> HumanGait:
    if text is None:
        text = resources.files("marcha").joinpath(HUMAN_CSV).read_text(encoding="utf-8")
    lines = text.splitlines()
    prov = tuple(l[1:].strip() for l in lines if l.startswith("#"))
    rows = list(csv.DictReader(l for l in lines if not l.startswith("#")))
    pct = np.array([float(r["gait_cycle_percent"]) for r in rows])
    mean = np.array([[float(r[f"{j}_mean_deg"]) for j in HUMAN_JOINTS] for r in rows])
    sd = np.array([[float(r[f"{j}_sd_deg"]) for j in HUMAN_JOINTS] for r in rows])
    if not (len(pct) >= 3 and np.allclose(np.diff(pct), pct[1] - pct[0]) and pct[0] == 0 and pct[-1] == 100):
        raise ValueError("human gait CSV: gait_cycle_percent must run 0..100 in equal steps")
    return HumanGait(pct, mean, sd, prov)


HUMAN = load_human()


def human_periodic_rows(h: HumanGait = HUMAN) -> np.ndarray:
    """The rows the interpolation uses: 0 % .. (100 - step) %; the 100 % row closes the cycle and is
    replaced by the 0 % row, so the reference is periodic (they differ by < 1 deg)."""
    return h.mean_deg[:-1]


def human_angles(phase, h: HumanGait = HUMAN) -> np.ndarray:
    """Human joint angles (deg, HUMAN_JOINTS order) at gait phase(s) in [0, 1), linear interpolation."""
    rows = human_periodic_rows(h)
    m = len(rows)
    ph = np.mod(np.asarray(phase, dtype=float), 1.0)
    pos = ph * m
    i = np.floor(pos).astype(int) % m
    f = (pos - np.floor(pos))[..., None]
    return rows[i] + (rows[(i + 1) % m] - rows[i]) * f


def map_joints(h_deg: np.ndarray, p: GaitParams, side: int) -> np.ndarray:
    """Human angles (..., 4) deg -> robot joint angles (..., 5) rad (q5 = 0), spec 1.1 signs."""
    scale = np.array([p.map_scale_q1, p.map_scale_q2, p.map_scale_q3, p.map_scale_q4])
    offset = np.array([p.map_offset_q1, p.map_offset_q2, p.map_offset_q3, p.map_offset_q4])
    side_sign = 1.0 if side == model.RIGHT else -1.0
    q = side_sign * np.array(JOINT_SIGN) * (scale * np.asarray(h_deg) + offset)
    out = np.zeros(q.shape[:-1] + (5,))
    out[..., :4] = np.radians(q)
    return out
