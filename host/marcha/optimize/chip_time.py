"""The firmware planner's time on the chip, by a proxy: every planner window's time from the GA
twin's evaluation count per instant, the poses of the played-consistent correction ([ga] correct)
and the CoM targets ([ga] fitness 1), the smoothing and sag slices, at bench-m4's flash-model figures
per operation (docs/search.md quotes them; host/tests/test_search.py holds the proxy to bench-m4's
own figure for the default gait's worst window within 10 %). The gait search (marcha.search)
checks each candidate's worst window against its budget with it.
"""
from __future__ import annotations

import numpy as np

# bench-m4's flash-model figures of the firmware planner (docs/performance.md, "budget lines"):
# one fitness evaluation (APP_MARCHA_EVALS_PER_SLICE's comment: about 82 us), the rest of an
# instant (its first slice samples the gait and begins the GA: 1.59 ms less its 4 evaluations),
# a smoothing or CoM/ZMP slice (longest 1.83 ms). On the default gait this model gives
# 2,105 evaluations x 82 us + 80 x 1.26 ms + 15 x 1.83 ms = 0.301 s for its worst window, the
# bench's own figure for it.
EVAL_S = 82e-6
INSTANT_S = 1.26e-3
SMOOTH_SLICE_S = 1.83e-3
POSE_BATCH = 16            # lib/app APP_MARCHA_POSE_BATCH
# The played-consistent correction ([ga] correct, lib/gait_optimizer ga_correct.c) before a window's
# GA, and with [ga] fitness 1 each instant's CoM target (the IK pose at the corrected hip): their
# cost is the IK poses and multi-body ZMPs they compute (consistent.correction_window: each
# iteration's range and a neighbour each side; one pose an instant for the targets; the
# convolutions are a few multiply-adds a tap). Per pose, by the flash model: 0.37 ms, from bench-m4's
# default-gait window on the ZMP under the sole (Zy 10, Zx 20; lib/gait summing the moving reference
# from its line walkers): 0.368 s worst of 7 windows, of which 0.135 s GA and instants by the figures
# above, 0.032 s sag slices and 598 poses (0.336 ms each; docs/performance.md, which
# test_the_planner_proxy_matches_bench_m4_on_the_default_gait holds the proxy to within 10 %). On
# the ZMP at the footprint's centre a pose costs more (0.407 s: about 0.45 ms), so there the proxy
# reads low by about a tenth. Before the cart-table memo a pose took 1.07 ms.
CORRECT_POSE_S = 0.37e-3
# [app] sag_ff > 0: the window's sag slices (lib/app APP_MARCHA_SAG_BATCH instants each, 1.60 ms
# by the flash model: bench-m4's "sag feed-forward slice")
SAG_BATCH = 4
SAG_SLICE_S = 1.60e-3


def correction_poses(ref, iterations: int, fitness: int = 0) -> np.ndarray:
    """The poses (IK and multi-body ZMP) the windowed correction computes per planner window (one
    window per step of samples_per_step instants; 0 iterations: none), and with fitness 1 one more
    an instant (its CoM target)."""
    from marcha.gait import reference as gait
    from marcha.optimize import consistent
    n, w = len(ref.zmp), ref.params.samples_per_step
    targets = np.array([min(s0 + w, n) - s0 for s0 in range(0, n, w)]) if fitness == 1 else 0
    if not iterations:
        return np.zeros(-(-n // w), dtype=int) + targets
    margin, start = consistent.window_margin(ref), gait.start_samples(ref.params)
    return np.array([sum(min(hi + 1, n) - max(lo - 1, 0)
                         for lo, hi in consistent.window_ranges(n, s0, min(s0 + w, n), iterations, margin, start))
                     for s0 in range(0, n, w)]) + targets


def window_times_s(evals: np.ndarray, n: int, harmonics: int, poses=None, sag: bool = False) -> np.ndarray:
    """The planner's time per window (windows of n instants) on the chip, by the proxy above; poses:
    the correction's poses per window (correction_poses; None: no correction); sag: the sag
    feed-forward's slices ([app] sag_ff > 0)."""
    w = -(-len(evals) // n)
    smooth = (10 + -(-n // POSE_BATCH)) * SMOOTH_SLICE_S if harmonics > 0 else 0.0
    smooth += -(-n // SAG_BATCH) * SAG_SLICE_S if sag else 0.0
    pz = np.zeros(w) if poses is None else np.asarray(poses, dtype=float)
    return np.array([float(evals[i * n:(i + 1) * n].sum()) * EVAL_S + n * INSTANT_S + smooth + pz[i] * CORRECT_POSE_S
                     for i in range(w)])
