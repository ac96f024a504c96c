"""Sensor models of the physics world: the MPU-6050 IMU and the soles' FSR 402 cells on the ADC.

Figures from the parts' datasheets (robot.toml [imu], [soles], with their sources); what is an
assumption is said where it is used. Everything is seeded: the same seed and the same calls give
the same readings bit for bit.

The MPU-6050 is marcha.physics.imu's (``Mpu6050``), the soles' cells and ADC marcha.physics.soles'
(``Soles``); ``WorldSensors`` steps both with a World and gives the lockstep state frame's
registers, counts and truth.
"""
from __future__ import annotations

import numpy as np

from marcha.model.sensors import CHANNELS, DEFAULT_SEED, IMU, SOLES, ImuParams, SoleParams
from marcha.physics.imu import ImuConfig, Mpu6050
from marcha.physics.soles import Soles

LOADED_N = 0.1      # the truth block's CoP is valid from this load (N) on


class WorldSensors:
    """The sensors of a World (marcha.physics.world): step() after every physics step (or every
    held step on the stand), then registers(), counts() and truth() for the state frame."""

    def __init__(self, world, seed: int = DEFAULT_SEED, imu: ImuParams = IMU, soles: SoleParams = SOLES):
        self.world = world
        dt = float(getattr(world, "timestep_s", 0.001))
        self.imu = Mpu6050(seed, imu, dt)
        self.soles = Soles(seed, soles, dt)

    def configure(self, cfg: ImuConfig, adc_bits: int, adc_averaging: int) -> None:
        self.imu.configure(cfg)
        if (adc_bits, adc_averaging) != (self.soles.adc.bits, self.soles.adc.averaging):
            self.soles.adc.configure(adc_bits, adc_averaging)

    def step(self, held: bool = False) -> None:
        """After a physics step; held: the robot is on its stand (still, feet unloaded). On an uneven
        floor (bumps) a sole contact away from the corners counts on its quadrant's cell."""
        w = self.world
        if held:
            r = w.imu_rotation()   # held still: the specific force is -g (a slope tilts g in the floor's frame)
            self.imu.step(np.zeros(3), r.T @ -np.asarray(w.model.opt.gravity, dtype=float))
            self.soles.step(np.zeros(CHANNELS))
            return
        self.imu.step(w.sensor("imu_gyro"), w.sensor("imu_accel"))
        self.soles.step(w.cell_loads())

    def registers(self) -> tuple[int, ...]:
        return self.imu.registers()

    def counts(self) -> tuple[int, ...]:
        return self.soles.counts()

    def truth(self, held: bool = False) -> dict:
        """Per foot: normal force (N), CoP (world x, y mm, None below LOADED_N); the CoM (mm, world)
        and its velocity (mm/s); the torso's angular velocity (rad/s, torso frame)."""
        w = self.world
        com = w.sensor("com") * 1000.0
        if held:
            return {"foot_n": np.zeros(2), "cop_mm": [None, None], "com_mm": com, "com_vel_mm_s": np.zeros(3),
                    "omega_rad_s": np.zeros(3)}
        n, cop = w.foot_loads()
        return {"foot_n": n, "cop_mm": [c if f >= LOADED_N else None for f, c in zip(n, cop)], "com_mm": com,
                "com_vel_mm_s": w.sensor("com_vel") * 1000.0, "omega_rad_s": w.sensor("torso_gyro").copy()}
