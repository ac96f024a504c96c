"""The robustness set with the firmware in the loop: one SITL and its bridge per case, `jobs` cases at
a time (each case is a process pair that runs in lockstep, so one core a case); the targets blocks
of a set's rows (host/marcha/data/targets.toml), for the firmware's walks and the Python playback's."""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

from marcha.inloop.run import Walk, run_case


def run_cases(walk: Walk, cases, jobs: int = 2, progress: bool = True, stop_on_fall: bool = False) -> list[dict]:
    """The figures of every case (marcha.physics.walk_figures.metrics, engine "sitl"), in the order of
    ``cases``; a fall ends its case when stop_on_fall (the figures then stop there, as
    marcha.physics.walk.play's do)."""
    from tqdm import tqdm
    walk.plan                        # planned once, before the workers share it
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as ex, \
            tqdm(total=len(cases), desc="robustness (SITL)", unit="case", disable=not progress, leave=False) as bar:
        futs = [ex.submit(run_case, walk, v, stop_on_fall) for v in cases]
        out = []
        for f in futs:
            out.append(f.result())
            bar.update(1)
    rows = []
    for r in out:
        m = dict(r.metrics)
        m["firmware_events"] = r.events
        rows.append(m)
    return rows


def robustness_targets(rows: list[dict], k: int, warn: bool = True) -> list[str]:
    """The physics targets (data/targets.toml) on the robustness rows, the worst case named; a warning
    first when the walk is not the targets' length."""
    from marcha.optimize import targets as tg
    t = tg.load()
    lines = []
    if warn and k != t.steps:
        lines.append(f"warning: [gait] k = {k}: the targets are defined on a {t.steps}-step walk ([gait] k = {t.steps})")
    vs = tg.verdicts(t.physics, [(r["case"], r) for r in rows])
    return lines + tg.format_block(vs, f"targets (host/marcha/data/targets.toml), physics, worst of {len(rows)} cases",
                                   worst_of="case")


def set_targets(rows: list[dict], k: int, warn: bool = True) -> list[str]:
    """The targets block over the rows of the nine cases, then one over the disturbance cases."""
    from marcha.physics import robustness
    classic = {v.name for v in robustness.CASES}
    a = [r for r in rows if r["case"] in classic]
    b = [r for r in rows if r["case"] not in classic]
    out = robustness_targets(a, k, warn) if a else []
    if b:
        lines = robustness_targets(b, k, warn=warn and not a)
        out += [l.replace(f"worst of {len(b)} cases", f"disturbances, worst of {len(b)} cases") for l in lines]
    return out
