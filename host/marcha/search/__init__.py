"""Gait search: the fastest gait that walks through the robustness set in physics (issue 17).

- ``space``: the search space file (TOML: ranges of gait / GA parameters, the run's settings and the
  constraints), validated like a parameter file; candidates in the unit cube <-> parameter sets;
- ``evaluate``: one candidate: the optimizer's walk, its played-trajectory figures, the on-chip
  planner proxy, the physics walk in every robustness case -> speed, margin, feasibility;
- ``engine``: where evaluations run (in process, a local process pool, a Dask cluster), results
  keyed by candidate index so every engine gives the same figures;
- ``run``: the CMA-ES loop (pycma), its checkpoint and resume, the front and the output files.
"""
