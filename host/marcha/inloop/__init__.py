"""Walks with the firmware in the loop: the SITL (build/native/marcha_sitl, the firmware application
on lib/dxl_sim's bus) on the physics world through the lockstep interface (marcha.physics.bridge),
measured with the figures of marcha.physics.walk_figures.

- ``run``: one case: a scripted walk of a parameter file on one world (a marcha.physics.variant.Variant,
  disturbances included), its walking figures against marcha.optimize's plan of the same file;
- ``cases``: the robustness set and the disturbance cases, run in parallel (one SITL and its bridge
  per case);
- ``limits``: the largest push (per direction and phase), slope and bump a walk survives, by
  bisection, cached so that an interrupted run resumes.

It sits above marcha.device (the SITL and its scripts) and marcha.physics (the world, the bridge,
the figures), below the command line and the doc generators.
"""
