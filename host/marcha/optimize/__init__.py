"""The per-instant optimizer's Python twin: the GA (``ga``: gene ranges and the GA itself) making the
same integer decisions as lib/gait_optimizer, with its set-up (``ga_setup``: genes, flags, units, the
C parameter set), one instant's reference (``instants``), the leg IK (``ga_ik``), the fitness
(``ga_fitness``), the smoothing (``ga_smooth``), its PRNG (``prng``) and the GA over a whole gait
with its figures (``gait_run``); the played-consistent hip (``consistent``), the Newton hip tool
(``newton``), and the joint trajectories a parameter set's walk plays in physics (``walks``:
reference, IK, GA); the firmware planner's time on the chip by bench-m4's figures (``chip_time``).
Imports marcha.gait and marcha.model."""
