"""The robustness set: one walk played in the nominal world and in perturbed ones.

Cases: nominal; servos half as stiff as set ("slope x2": the compliance slope the firmware writes,
[app] servo_slope, acts as twice that);
sole friction 0.5 and 1.0; leg link masses +10 % and -10 %; torso +10 %; 10 ms command latency;
all combined (slope x2, friction 0.5, links +10 %, torso +10 %, latency 10 ms: each case's adverse
side). Each case is an independent World, so the cases run in a process pool.

DISTURBANCES (marcha.physics.disturb): a 20 ms push on the pelvis in each of +x, -x, +y, -y at mid
single support of the walk's middle step; the floor 5 deg uphill, downhill and across; seeded bumps
(two seeds); the servos' rotor inertia, an assumption of robot.toml, at half and double.
ALL: both.
"""
from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

from marcha.physics.disturb import Push
from marcha.physics.walk import Trajectory, play
from marcha.physics.walk_figures import metrics
from marcha.physics.variant import Variant

CASES = (
    Variant("nominal"),
    Variant("slope x2", slope_factor=2.0),
    Variant("friction 0.5", friction=0.5),
    Variant("friction 1.0", friction=1.0),
    Variant("links +10 %", link_mass_scale=1.1),
    Variant("links -10 %", link_mass_scale=0.9),
    Variant("torso +10 %", torso_mass_scale=1.1),
    Variant("latency 10 ms", latency_s=0.010),
    Variant("all combined", slope_factor=2.0, friction=0.5, link_mass_scale=1.1, torso_mass_scale=1.1,
            latency_s=0.010),
)

PUSH_DV = 0.15          # m/s: under every open-loop limit of the defaults (docs/physics.md, "Limits")
DISTURBANCES = tuple(Variant(f"push {d} {PUSH_DV:g} m/s", push=Push(PUSH_DV, d, "mid-single"))
                     for d in ("+x", "-x", "+y", "-y")) + (
    Variant("slope up 5 deg", slope_deg=5.0),
    Variant("slope down 5 deg", slope_deg=-5.0),
    Variant("slope across 5 deg", cross_slope_deg=5.0),
    Variant("bumps 3 mm seed 1", bumps_mm=3.0, bumps_seed=1),
    Variant("bumps 3 mm seed 2", bumps_mm=3.0, bumps_seed=2),
    Variant("rotor inertia x0.5", rotor_inertia_scale=0.5),
    Variant("rotor inertia x2", rotor_inertia_scale=2.0),
)
ALL = CASES + DISTURBANCES
SETS = {"classic": CASES, "disturbances": DISTURBANCES, "all": ALL}


def _one(args) -> dict:
    traj, variant = args
    return metrics(play(traj, variant))


def run_cases(traj: Trajectory, cases=CASES, jobs: int = 2, progress: bool = True) -> list[dict]:
    """Metrics of every case, in the order of ``cases`` (the same figures for any jobs)."""
    from tqdm import tqdm
    work = [(traj, v) for v in cases]
    if jobs <= 1:
        it = map(_one, work)
        return list(tqdm(it, total=len(work), desc="robustness", unit="case", disable=not progress, leave=False))
    with ProcessPoolExecutor(max_workers=jobs) as ex:
        return list(tqdm(ex.map(_one, work), total=len(work), desc="robustness", unit="case",
                         disable=not progress, leave=False))
