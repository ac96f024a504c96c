"""Memory figures of the bench image: flash and RAM by symbol group from the linker map, section
sizes, the largest symbols, gcc's -fstack-usage frames and the static worst-case stack bound from a
call-graph walk over -fcallgraph-info=su."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

from marcha.bench.harness import HarnessError

# ---------------------------------------------------------------- memory
SIZE_LINE = re.compile(r"^\s+(0x[0-9a-f]+)\s+(0x[0-9a-f]+)\s+(\S+\.(?:o|a\(.*\)))\s*$")
MAP_SECTION = re.compile(r"^ (\.\S+)\s*$|^ (\.\S+)\s+(0x[0-9a-f]+)\s+(0x[0-9a-f]+)\s+(\S+)\s*$")


def _group(obj: str) -> str:
    if "libgcc" in obj:
        return "libgcc"
    if "libc_nano" in obj or "libg_nano" in obj or "newlib" in obj:
        return "newlib-nano"
    if "/lib/" in obj or obj.startswith("lib/"):
        m = re.search(r"lib/([^/]+)/", obj)
        return f"lib/{m.group(1)}" if m else obj
    if "bench_m4" in obj and "/firmware/" in obj:
        return "firmware (marcha_fw.c)"
    if "bench_m4" in obj:
        return "harness (test/bench_m4)"
    return Path(obj).name


def map_groups(map_path: Path) -> dict[str, dict[str, int]]:
    """Bytes per (symbol group, flash|ram) from the linker map's input sections."""
    groups: dict[str, dict[str, int]] = {}
    pending = None
    out_section = None
    for line in map_path.read_text().splitlines():
        if line.startswith("."):
            out_section = line.split()[0]
        if out_section not in (".text", ".data", ".bss", ".ARM.exidx"):
            continue
        m = MAP_SECTION.match(line)
        if m and m.group(1):
            pending = m.group(1)
            continue
        if m and m.group(2):
            pending = None
            size, obj = int(m.group(4), 16), m.group(5)
        elif pending and (m2 := re.match(r"^\s+(0x[0-9a-f]+)\s+(0x[0-9a-f]+)\s+(\S+)\s*$", line)):
            size, obj = int(m2.group(2), 16), m2.group(3)
            pending = None
        else:
            continue
        if size == 0:
            continue
        g = groups.setdefault(_group(obj), {"flash": 0, "ram": 0})
        if out_section == ".data":
            g["flash"] += size
            g["ram"] += size
        elif out_section == ".bss":
            g["ram"] += size
        else:
            g["flash"] += size
    return groups


def section_sizes(elf: Path) -> dict[str, int]:
    out = subprocess.run(["arm-none-eabi-size", "-A", str(elf)], capture_output=True, text=True,
                         check=True).stdout
    sizes = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0].startswith(".") and parts[1].isdigit():
            sizes[parts[0]] = int(parts[1])
    return sizes


def largest_symbols(elf: Path, n: int = 12) -> list[tuple[int, str, str]]:
    out = subprocess.run(["arm-none-eabi-nm", "--size-sort", "-S", "-r", str(elf)], capture_output=True,
                         text=True, check=True).stdout
    rows = []
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4:
            rows.append((int(parts[1], 16), parts[2], parts[3]))
    return rows[:n]


def stack_usage_files(obj_dir: Path) -> dict[str, int]:
    """Per-function frame sizes from gcc -fstack-usage (.su files)."""
    frames = {}
    for su in obj_dir.rglob("*.su"):
        for line in su.read_text().splitlines():
            parts = line.split("\t")
            if len(parts) >= 2 and parts[1].strip().isdigit():
                frames[parts[0].rsplit(":", 1)[-1]] = int(parts[1])
    return frames


# Indirect calls in the planner path and the functions they can reach (the GA calls its fitness
# through a pointer: ga_run_instant passes the model fitness). A static bound needs them named.
INDIRECT_TARGETS = ("model_fitness",)
CI_NODE = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
CI_EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
CI_FRAME = re.compile(r"\\n(\d+) bytes \((static|dynamic[^)]*)\)")


def static_stack_bounds(obj_dir: Path, entries, any_indirect=()) -> dict[str, tuple[int, list[str], list[str]]]:
    """Worst-case stack of each entry from gcc -fcallgraph-info=su (.ci files): its frame plus the
    deepest callee chain. Returns entry -> (bytes, deepest chain, functions without a frame size
    (libgcc helpers: not compiled with -fstack-usage, counted as 0))."""
    frames: dict[str, int] = {}
    edges: dict[str, set] = {}
    for ci in sorted(obj_dir.rglob("*.ci")):
        text = ci.read_text()
        for m in CI_NODE.finditer(text):
            f = CI_FRAME.search(m.group(2))
            if f:
                frames[m.group(1)] = int(f.group(1))
        for m in CI_EDGE.finditer(text):
            edges.setdefault(m.group(1), set()).add(m.group(2))
    by_short = {}
    for t in frames:
        by_short.setdefault(t.rsplit(":", 1)[-1], t)
    indirect = {t for t in frames if t.rsplit(":", 1)[-1] in INDIRECT_TARGETS}

    mode = {"any": False}
    # functions whose address is taken (a data or MOVW/MOVT relocation, not a call): the only
    # possible targets of a function-pointer call
    taken_short: set = set()
    for obj in sorted(obj_dir.rglob("*.o")):
        if "bench_m4" in str(obj.relative_to(obj_dir)) or "lib/sensor_sim" in str(obj.relative_to(obj_dir)):
            continue  # the harness takes addresses only to keep code linked; lib/sensor_sim is its plant
        rel = subprocess.run(["arm-none-eabi-objdump", "-r", str(obj)], capture_output=True, text=True).stdout
        for line in rel.splitlines():
            parts = line.split()
            if len(parts) == 3 and parts[1].startswith("R_ARM_") and "CALL" not in parts[1] and "JUMP" not in parts[1]:
                taken_short.add(parts[2])
    taken = {t for t in frames if t.rsplit(":", 1)[-1] in taken_short}

    def resolve(name, path):
        if name == "__indirect_call":
            if mode["any"]:
                # conservative: a function pointer may reach any address-taken function not
                # already on the path (the firmware's ports: planner, bus, board)
                return {t for t in taken if t not in path}
            return indirect
        return {name if name in frames else by_short.get(name, name)}

    memo: dict[str, tuple[int, list[str]]] = {}
    unknown: set = set()

    def worst(fn, path):
        if fn in memo:
            return memo[fn]
        if fn in path:
            if mode["any"]:
                return 0, []  # an artefact of the conservative pointer resolution, not real recursion
            raise HarnessError(f"recursion in the planner's call graph: {' -> '.join(path + [fn])}")
        if fn not in frames:
            unknown.add(fn)
            return 0, [fn]
        best, chain = 0, []
        # sorted: the memo of the conservative pointer resolution depends on the walk order, which
        # must not change between runs (set order follows the per-process string hash)
        for callee in sorted(edges.get(fn, ())):
            for c in sorted(resolve(callee, path + [fn])):
                n, ch = worst(c, path + [fn])
                if n > best or not chain:
                    best, chain = n, ch
        res = (frames[fn] + best, [fn] + chain)
        memo[fn] = res
        return res

    out = {}
    for e in list(entries) + list(any_indirect):
        name = by_short.get(e, e)
        if mode["any"] != (e in any_indirect):
            memo.clear()
        mode["any"] = e in any_indirect
        if name not in frames:
            continue
        unknown.clear()
        n, chain = worst(name, [])
        out[e] = (n, [c.rsplit(":", 1)[-1] for c in chain], sorted(u.rsplit(":", 1)[-1] for u in unknown))
    return out




def functions_in(map_path: Path, obj_part: str) -> set[str]:
    """Names of the functions (-ffunction-sections: input sections .text.NAME) that the objects whose
    path contains obj_part define, from the linker map."""
    names, pending = set(), None
    for line in map_path.read_text().splitlines():
        m = re.match(r"^ \.text\.(\S+)(?:\s+0x[0-9a-f]+\s+0x[0-9a-f]+\s+(\S+))?\s*$", line)
        if m:
            if m.group(2):
                if obj_part in m.group(2):
                    names.add(m.group(1))
                pending = None
            else:
                pending = m.group(1)
            continue
        if pending and (m2 := re.match(r"^\s+0x[0-9a-f]+\s+0x[0-9a-f]+\s+(\S+)\s*$", line)):
            if obj_part in m2.group(1):
                names.add(pending)
        pending = None
    return names
