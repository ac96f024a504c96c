"""lib/ builds for the Teensy 3.1 (Cortex-M4, soft float) and uses no floating point at all.

The chip has no FPU, so every float or double operation would become a libgcc soft-float call
(__aeabi_fadd, __aeabi_dmul, __aeabi_f2d, ...). This test cross-compiles every lib/ source exactly
as `make m4` does and fails if any object references one of them.
"""
import re
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SOFT_FLOAT = re.compile(r"__aeabi_(f|d|[ui]2[fd]|[fd]2|l2[fd]|ul2[fd])\w*|__(add|sub|mul|div|neg|cmp|fix|float|extend|trunc)\w*[sdt]f\w*")


def _m4_objects(tmp_path):
    if shutil.which("arm-none-eabi-gcc") is None:
        pytest.fail("arm-none-eabi-gcc not found: run `make setup` (installs gcc-arm-none-eabi and newlib)")
    out = tmp_path / "m4"
    subprocess.run(["make", "-s", "-C", str(REPO), f"M4={out}", "m4"], check=True, capture_output=True, text=True)
    objs = sorted(out.rglob("*.o"))
    assert objs, "make m4 built no object"
    return objs


def test_lib_compiles_for_cortex_m4_without_soft_float(tmp_path):
    objs = _m4_objects(tmp_path)
    offenders = {}
    for o in objs:
        undef = subprocess.run(["arm-none-eabi-nm", "-u", str(o)], check=True, capture_output=True, text=True).stdout
        hits = sorted({m.group(0) for m in SOFT_FLOAT.finditer(undef)})
        if hits:
            offenders[str(o.relative_to(tmp_path))] = hits
    assert offenders == {}, f"soft-float calls in lib/ (no FPU on the Teensy 3.1): {offenders}"


def test_soft_float_detector_catches_a_float(tmp_path):
    src = tmp_path / "f.c"
    src.write_text("float half(float x) { return x * 0.5f; }\ndouble thrice(double x) { return x * 3.0; }\n")
    if shutil.which("arm-none-eabi-gcc") is None:
        pytest.fail("arm-none-eabi-gcc not found: run `make setup`")
    obj = tmp_path / "f.o"
    subprocess.run(["arm-none-eabi-gcc", "-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=soft", "-O2", "-c", str(src),
                    "-o", str(obj)], check=True)
    undef = subprocess.run(["arm-none-eabi-nm", "-u", str(obj)], check=True, capture_output=True, text=True).stdout
    assert {"__aeabi_fmul", "__aeabi_dmul"} <= {m.group(0) for m in SOFT_FLOAT.finditer(undef)}
