"""The physics world's variants: a robustness perturbation of the nominal world (servo stiffness,
friction, masses, latency, compliance) and its disturbances (rotor inertia, floor slopes, bumps, a
push; marcha.physics.disturb), each checked against its range before a World is built on it."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from marcha.physics.disturb import BUMP_SHAPES, BUMPS_MAX_MM, SEED_MAX, SLOPE_MAX_DEG, DisturbanceError, Push
from marcha.physics.servo import REGISTER_RANGE


@dataclass(frozen=True)
class Variant:
    """A robustness perturbation of the nominal world (1.0 / None / 0 = nominal)."""
    name: str = "nominal"
    slope_factor: float = 1.0          # compliance slope x factor (2.0: servos half as stiff, e.g. 32 acting as 64)
    friction: float | None = None      # sole-floor friction (None: robot.toml [physics] friction)
    link_mass_scale: float = 1.0       # every leg link's mass (and inertia) x scale
    torso_mass_scale: float = 1.0      # the torso's mass (and inertia) x scale
    latency_s: float = 0.0             # goal writes take effect this much later
    # every servo's compliance registers (margin, slope, punch; CW = CCW) at the start, as the firmware
    # writes them at torque-on from the parameter file's [app] servo_margin/slope/punch (None: the
    # servo's factory values of robot.toml [servo_model.factory])
    compliance: tuple[int, int, int] | None = None
    # disturbances (marcha.physics.disturb): the servos' rotor inertia x scale (an assumption of
    # robot.toml [servo_model]); a floor rising along +x by slope_deg (negative: downhill) and towards
    # +y by cross_slope_deg (gravity tilted in the floor's frame); seeded box bumps up to bumps_mm high;
    # a push during the walk (the driver applies it at its walk time: World.push)
    rotor_inertia_scale: float = 1.0
    slope_deg: float = 0.0
    cross_slope_deg: float = 0.0
    bumps_mm: float = 0.0
    bumps_seed: int = 1
    bumps_shape: str = "dome"
    push: Push | None = None

    def check(self) -> "Variant":
        for f, lo, hi in (("slope_factor", 0.05, 20.0), ("link_mass_scale", 0.1, 10.0),
                          ("torso_mass_scale", 0.1, 10.0), ("latency_s", 0.0, 1.0),
                          ("rotor_inertia_scale", 0.05, 20.0), ("slope_deg", -SLOPE_MAX_DEG, SLOPE_MAX_DEG),
                          ("cross_slope_deg", -SLOPE_MAX_DEG, SLOPE_MAX_DEG), ("bumps_mm", 0.0, BUMPS_MAX_MM)):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not lo <= v <= hi:
                raise ValueError(f"variant {self.name}: {f} = {v!r} outside {lo:g}..{hi:g}")
        if isinstance(self.bumps_seed, bool) or not isinstance(self.bumps_seed, (int, np.integer)) \
                or not 0 <= self.bumps_seed <= SEED_MAX:
            raise ValueError(f"variant {self.name}: bumps_seed = {self.bumps_seed!r}: an integer 0..{SEED_MAX}")
        if self.bumps_shape not in BUMP_SHAPES:
            raise ValueError(f"variant {self.name}: bumps_shape = {self.bumps_shape!r}: one of {', '.join(BUMP_SHAPES)}")
        if self.push is not None:
            if not isinstance(self.push, Push):
                raise ValueError(f"variant {self.name}: push = {self.push!r}: a marcha.physics.disturb.Push")
            try:
                self.push.check()
            except DisturbanceError as e:
                raise ValueError(f"variant {self.name}: {e}") from None
        if self.friction is not None and not 0.0 < self.friction <= 5.0:
            raise ValueError(f"variant {self.name}: friction = {self.friction} outside (0, 5]")
        if self.compliance is not None:
            if len(self.compliance) != 3:
                raise ValueError(f"variant {self.name}: compliance = {self.compliance!r}: (margin, slope, punch)")
            for f, v, reg in zip(("margin", "slope", "punch"), self.compliance,
                                 ("cw_compliance_margin", "cw_compliance_slope", "punch")):
                lo, hi = REGISTER_RANGE[reg]
                if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
                    raise ValueError(f"variant {self.name}: compliance {f} = {v!r} outside {lo}..{hi}")
        return self



def nominal_variant() -> Variant:
    return Variant()


def with_name(v: Variant, name: str) -> Variant:
    return replace(v, name=name)
