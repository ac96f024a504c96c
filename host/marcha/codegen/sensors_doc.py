"""The generated figures of docs/hardware.md and the sensor parts of docs/physics.md: the FSR 402's
reading through the divider and the ADC, the MPU-6050 model's low-pass filters and noise, the
lockstep frames' sizes (marcha.model.sensors, marcha.physics.imu, marcha.physics.lockstep;
`make gen` writes them through marcha.codegen.docs)."""
from __future__ import annotations

import math

FSR_FORCES_N = (0.0, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 7.4, 10.0, 14.8, 20.0)


def fsr_table() -> dict:
    """The FSR 402 at forces: resistance, the divider's output, the 12-bit counts and the force a count
    is worth there (the nominal curve)."""
    from marcha.model.sensors import SOLES
    rows = ["| force (N) | FSR 402 (kOhm) | pin (V) | counts (12 bits) | mN per count |", "|---|---|---|---|---|"]
    for f in FSR_FORCES_N:
        r = float(SOLES.fsr_ohm(f))
        v = float(SOLES.ratio(r)) * SOLES.adc_vref_v
        c = int(SOLES.counts(f))
        if f >= SOLES.fsr.actuation_n:
            d = f * 0.01                                   # the curve's slope just above f
            dc = (float(SOLES.ratio(SOLES.fsr_ohm(f + d))) - float(SOLES.ratio(SOLES.fsr_ohm(f)))) * 4096 / d
            res = f"{1000.0 / dc:.1f}"
        else:
            res = "-"
        ohm = f"{r / 1000:,.0f}" if r >= 1e6 else f"{r / 1000:.2f}"
        rows.append(f"| {f:g} | {ohm} | {v:.3f} | {c} | {res} |")
    return {"table": "\n".join(rows)}


def imu_table() -> dict:
    """Per DLPF_CFG: the register map's bandwidth and delay, the model filter's group delay, the noise
    that comes out (gyro deg/s, accel mg rms) and in LSB at the configuration the firmware writes."""
    from marcha.model.sensors import IMU
    from marcha.physics.imu import filter_enbw_hz, group_delay_ms, noise_rms
    fs_g, fs_a = (IMU.gyro_config >> 3) & 3, (IMU.accel_config >> 3) & 3
    rows = ["| DLPF_CFG | accel bandwidth / delay (register map) | gyro bandwidth / delay (register map) | "
            "model group delay accel / gyro | gyro noise rms | accel noise rms | at the firmware's full scales |",
            "|---|---|---|---|---|---|---|"]
    for c in range(7):
        g, a = noise_rms(IMU, c)
        rows.append(f"| {c} | {IMU.dlpf_accel_hz[c]:g} Hz / {IMU.dlpf_accel_delay_ms[c]:g} ms | "
                    f"{IMU.dlpf_gyro_hz[c]:g} Hz / {IMU.dlpf_gyro_delay_ms[c]:g} ms | "
                    f"{group_delay_ms(IMU.dlpf_accel_hz[c]):.1f} / {group_delay_ms(IMU.dlpf_gyro_hz[c]):.1f} ms | "
                    f"{g:.4f} deg/s | {a * 1000:.2f} mg | {g * IMU.gyro_lsb_per_dps[fs_g]:.2f} / "
                    f"{a * IMU.accel_lsb_per_g[fs_a]:.1f} LSB |")
    enbw = filter_enbw_hz(IMU.dlpf_gyro_hz[2], 1000.0)
    return {"table": "\n".join(rows), "enbw2": f"{enbw:.1f}",
            "rms2": f"{IMU.gyro_noise_dps_rthz * math.sqrt(enbw):.3f}"}


def lockstep_sizes() -> dict:
    from marcha.physics import lockstep as B
    return {"version": str(B.VERSION), "cmd": str(B.cmd_size(10)), "state": str(B.state_size(10)),
            "cmd_v1": str(20 + 14 * 10 + 4), "state_v1": str(20 + 8 * 10 + 24 + 4)}


FSR_TABLE = "\n{table}\n"
IMU_TABLE = "\n{table}\n\nThe datasheet's total RMS noise, 0.05 deg/s at DLPF_CFG 2 (100 Hz), is the density over the filter's " \
            "noise bandwidth: the model's filter at DLPF_CFG 2 has an ENBW of {enbw2} Hz, so {rms2} deg/s.\n"
LOCKSTEP_SIZES = "version {version}: {cmd} bytes to the physics and {state} back for 10 servos (version 1: {cmd_v1} and " \
                 "{state_v1})"
