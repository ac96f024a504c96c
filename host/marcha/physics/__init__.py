"""The physics world of marcha: the Bioloid GP in MuJoCo behind ten simulated AX-18A servos.

- ``model``: the MJCF generated from robot.toml (bodies, joints, inertias, soles, floor);
- ``servo``: the AX-18A model (compliance margin / slope / punch, torque-speed line, registers);
- ``world``: ``World``, the API the SITL bridge and ``marcha physics`` use (its read-outs: ``readings``);
- ``variant``: ``Variant``, the perturbations and disturbances a World is built with.
"""
import os

# headless rendering (the GIF of `marcha physics play`): EGL unless the user chose another backend;
# mujoco reads this when it loads, so marcha.physics must be imported first
os.environ.setdefault("MUJOCO_GL", "egl")

from marcha.physics.servo import REGISTERS, ServoBank, ServoParams, load_servo_params
from marcha.physics.variant import Variant
from marcha.physics.world import N_JOINTS, World

__all__ = ["World", "Variant", "N_JOINTS", "REGISTERS", "ServoBank", "ServoParams", "load_servo_params"]
