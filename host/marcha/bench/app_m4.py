"""On-target cost of lib/app's smoothing slices (issue 6), on the emulated Cortex-M4 of
`make bench-m4` (marcha.bench.m4.Target): each slice the real planner runs after a window's GA
instants (one joint smoothed per slice, then the CoM/ZMP batches), test/bench_m4/bench_app.c.

    make build/bench_m4/bench.elf && .venv/bin/python -m marcha.bench.app_m4 [--json FILE]

`make bench-m4` runs it after the planner's cases and writes build/bench_m4/app_figures.json.
"""
import json
from pathlib import Path

import click

from marcha.bench.m4 import Target, fmt_t

CASES = ((0, "the default window with smoothing on (harmonics 10; the defaults' 0 runs no smoothing slice)"),
         (1, "a window at the work bound (n x h = 512)"))


@click.command()
@click.option("--elf", type=click.Path(exists=True, path_type=Path), default=Path("build/bench_m4/bench.elf"),
              show_default=True)
@click.option("--json", "json_path", type=click.Path(path_type=Path), help="also write the figures to this JSON file")
def main(elf: Path, json_path: Path | None) -> None:
    tgt = Target(elf)
    cases = []
    for idx, label in CASES:
        tgt.call("bench_app_setup", idx)
        click.echo(f"smoothing slices, {label}:")
        runs = []
        while len(runs) < 20:
            r = tgt.call("bench_app_slice", idx)
            runs.append(r)
            done, n, h = r.out[0], r.out[1], r.out[2]
            i = len(runs)
            kind = f"joint {i - 1}" if i <= 10 else f"CoM/ZMP batch {i - 10}"
            click.echo(f"  slice {i:>2} ({kind:<16}) {r.instructions:>10,} instr  {fmt_t(r.instructions, r.cycles)}")
            if done < 0 or done == n:
                break
        worst = max(runs, key=lambda x: x.cycles or x.instructions)
        click.echo(f"  n = {n}, h = {h}: {len(runs)} slices, complete = {done == n}; worst slice "
                   f"{worst.instructions:,} instr  {fmt_t(worst.instructions, worst.cycles)}")
        joints, batches = runs[:10], runs[10:]
        cases.append({"label": label, "n": n, "h": h, "slices": len(runs), "complete": done == n,
                      "joint_instr": max(r.instructions for r in joints), "joint_cycles": max(r.cycles for r in joints),
                      "batch_instr": max(r.instructions for r in batches), "batches": len(batches),
                      "batch_cycles": max(r.cycles for r in batches)})
    if json_path:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps({"cases": cases}, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
