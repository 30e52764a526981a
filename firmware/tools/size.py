"""Cortex-M4 cost of the core: bytes, stack and instructions per control step (make size).

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

Bytes come from arm-none-eabi-size and the objects' symbol tables, stack from
-fstack-usage along the call graph, and instruction counts from running the linked
bench image (tests/arm/bench.c) in Unicorn as a Cortex-M4: bench_prepare brings every
law to steady state mid-trajectory, then each <law>_step is called on its own and
every instruction it executes, callees included, is counted. Cycles are only a model
estimate (zero wait states, Cortex-M4 TRM timings), never a measurement. With --image
(the board image), also the RAM of the feed-forward profile's knots and what a 60 s
profile of it takes.
"""

import argparse
import bisect
import dataclasses
import json
import pathlib
import subprocess
import sys

from elftools.elf.elffile import ELFFile
from unicorn import UC_ARCH_ARM, UC_HOOK_CODE, UC_MODE_MCLASS, UC_MODE_THUMB, Uc, arm_const

from callgraph import Program, reach, read_instructions, read_program
from check_integer_only import STEP_FUNCTIONS

# Instructions per TDE-HTSMC step, worst over the measured ticks: the paper's plain form
# (eq. (14)) keeps its 200; the default law's filters, slew limit and reversal lead may take
# up to 300 (docs/control.md says what each form adds).
GOAL_STEP_INSTRUCTIONS = {"tdesmc_paper": 200, "tdesmc": 300}
GOAL_LUT_PLUS_CODE = 6 * 1024  # bytes

# Measured laws: report name -> (step function, bench state symbol).
LAWS = {
    "tdesmc": ("tdesmc_step", "bench_tdesmc"),
    "tdesmc_paper": ("tdesmc_step", "bench_tdesmc_paper"),
    "lsmc": ("lsmc_step", "bench_lsmc"),
    "pid": ("pid_step", "bench_pid"),
}
LAW_STEPS = ["tdesmc_step", "lsmc_step", "pid_step"]
MEASURED_TICKS = 100  # consecutive steps for the min/max beside the single step
LUT_PROBE_Q16 = 0x8000  # 0.5: interpolates inside the tables
# The bench's reference of a tick: the sequence and the move it evaluates.
REFERENCE_FUNCTIONS = ("traj_seq_eval", "traj_eval")

# The feed-forward profile in the board image (firmware/app/ffwd_play.c): int16 knots,
# 16 or 32 ticks apart (firmware/core/ffwd.h).
PROFILE_SYMBOL = "knots"
PROFILE_KNOT_TICKS = (16, 32)
PROFILE_SECONDS = 60

# tests/arm/mps2-an386.ld: SSRAM1 holds the image, SSRAM2 .bss and the stack.
MEMORY_REGIONS = [(0x00000000, 4 << 20), (0x20000000, 2 << 20)]
RETURN_ADDRESS = 0x003ffff0  # unused SSRAM1 word: a call ends when it returns here


def section_totals(size_tool: str, objects: list[str]) -> dict[str, int]:
    """text, data and bss of the objects, as arm-none-eabi-size -t sums them."""
    out = subprocess.run([size_tool, "-t", *objects], check=True, capture_output=True,
                         text=True).stdout
    text, data, bss = (int(v) for v in out.splitlines()[-1].split()[:3])
    return {"text": text, "data": data, "bss": bss}


def read_stack_frames(lib_dir: pathlib.Path) -> dict[str, int]:
    """Frame bytes per function from the .su files of -fstack-usage."""
    frames = {}
    for su in lib_dir.rglob("*.su"):
        for line in su.read_text().splitlines():
            where, size, _kind = line.split("\t")
            frames[where.rsplit(":", 1)[1]] = int(size)
    return frames


def worst_stack(program: Program, frames: dict[str, int], name: str,
                path: frozenset = frozenset()) -> int:
    """Deepest stack below name along the call graph; a call back into the path (the app's
    parameter and state modules call each other, never unboundedly) is not followed."""
    path = path | {name}
    deepest = max((worst_stack(program, frames, c, path) for c in program.callees(name)
                   if c not in path and c in frames), default=0)
    return frames[name] + deepest


class Target:
    """The bench image in Unicorn as a Cortex-M4; calls functions and traces them."""

    def __init__(self, elf_path: str, regions=MEMORY_REGIONS, return_address=None):
        self.uc = Uc(UC_ARCH_ARM, UC_MODE_THUMB | UC_MODE_MCLASS)
        self.uc.ctl_set_cpu_model(arm_const.UC_CPU_ARM_CORTEX_M4)
        self.return_address = RETURN_ADDRESS if return_address is None else return_address
        for base, size in regions:
            self.uc.mem_map(base, size)
        with open(elf_path, "rb") as f:
            elf = ELFFile(f)
            for segment in elf.iter_segments("PT_LOAD"):
                self.uc.mem_write(segment["p_vaddr"], segment.data())
            symbols = list(elf.get_section_by_name(".symtab").iter_symbols())
        self.address = {s.name: s["st_value"] for s in symbols}
        functions = sorted((s["st_value"] & ~1, s["st_size"], s.name) for s in symbols
                           if s["st_info"]["type"] == "STT_FUNC")
        self.function_starts = [start for start, _, _ in functions]
        self.function_spans = functions
        # Hooked once, before anything is translated: Unicorn only instruments code it
        # translates after the hook exists, and keeps translations cached.
        self.trace: list | None = None
        self.uc.hook_add(UC_HOOK_CODE, self._on_instruction)

    def read_i32(self, symbol: str) -> int:
        return int.from_bytes(self.uc.mem_read(self.address[symbol], 4), "little", signed=True)

    def call(self, function: str, *args: int, trace: list | None = None) -> int:
        """Run function(args) to its return; append (address, size) per instruction."""
        for reg, value in zip((arm_const.UC_ARM_REG_R0, arm_const.UC_ARM_REG_R1,
                               arm_const.UC_ARM_REG_R2, arm_const.UC_ARM_REG_R3), args,
                               strict=False):  # up to four arguments
            self.uc.reg_write(reg, value & 0xffffffff)
        self.uc.reg_write(arm_const.UC_ARM_REG_SP, self.address["__stack_top__"])
        self.uc.reg_write(arm_const.UC_ARM_REG_LR, self.return_address | 1)
        self.trace = trace
        self.uc.emu_start(self.address[function] | 1, self.return_address)
        self.trace = None
        r0 = self.uc.reg_read(arm_const.UC_ARM_REG_R0)
        return r0 - (1 << 32) if r0 >= 1 << 31 else r0

    def _on_instruction(self, _uc, address: int, size: int, _data) -> None:
        if self.trace is not None:
            self.trace.append((address, size))

    def function_at(self, address: int) -> str:
        start, size, name = self.function_spans[bisect.bisect(self.function_starts, address) - 1]
        return name if address < start + size else "?"


def model_cycles(trace: list, instructions: dict[int, tuple[str, str]]) -> int:
    """Cortex-M4 cycles with zero wait states: loads and stores 2 (doubles 3),
    multiple transfers 1 + registers, taken branches 1 + 2 for the refill."""
    cycles = 0
    for i, (address, size) in enumerate(trace):
        mnemonic, operands = instructions[address]
        if mnemonic.startswith(("ldrd", "strd")):
            cost = 3
        elif mnemonic.startswith(("ldm", "stm", "push", "pop")):
            cost = 1 + operands.count(",") + 1
        elif mnemonic.startswith(("ldr", "str")):
            cost = 2
        elif mnemonic.startswith(("sdiv", "udiv")):
            cost = 12
        else:
            cost = 1
        next_address = trace[i + 1][0] if i + 1 < len(trace) else RETURN_ADDRESS
        cycles += cost + (2 if next_address != address + size else 0)
    return cycles


@dataclasses.dataclass
class StepCost:
    instructions: int
    cycles_model: int
    by_function: dict[str, int]
    output: int


def measure_step(target: Target, instructions: dict, function: str, state: str) -> StepCost:
    trace: list = []
    u = target.call(function, target.address[state], target.address["bench_ref"],
                    target.read_i32("bench_angle"), trace=trace)
    by_function: dict[str, int] = {}
    for address, _ in trace:
        name = target.function_at(address)
        by_function[name] = by_function.get(name, 0) + 1
    return StepCost(len(trace), model_cycles(trace, instructions), by_function, u)


def measure_laws(bench_elf: str, objdump: str) -> dict:
    target = Target(bench_elf)
    instructions = read_instructions(objdump, bench_elf)
    target.call("bench_prepare")
    costs: dict[str, list[StepCost]] = {law: [] for law in LAWS}
    reference: list[int] = []  # traj_seq_eval's share of bench_next: one reference a tick
    for _ in range(MEASURED_TICKS):
        for law, (function, state) in LAWS.items():
            cost = measure_step(target, instructions, function, state)
            if not target.call("bench_unsaturated", cost.output):
                sys.exit(f"{law}: output {cost.output} on a limit; the bench is not steady")
            costs[law].append(cost)
        trace = []
        target.call("bench_next", trace=trace)
        reference.append(sum(target.function_at(a) in REFERENCE_FUNCTIONS for a, _ in trace))
    lut = {}
    trace: list = []
    target.call("tanh_q16", LUT_PROBE_Q16, trace=trace)
    lut["tanh_q16"] = len(trace)
    return {
        "step_instructions": {law: c[0].instructions for law, c in costs.items()},
        "step_instructions_range": {
            law: [min(x.instructions for x in c), max(x.instructions for x in c)]
            for law, c in costs.items()},
        "step_cycles_model": {law: c[0].cycles_model for law, c in costs.items()},
        "step_instructions_by_function": {
            law: dict(sorted(c[0].by_function.items(), key=lambda kv: -kv[1]))
            for law, c in costs.items()},
        "lut_instructions": lut,
        "reference_instructions": [min(reference), max(reference)],
    }


def measure(prefix: str, lib_dir: pathlib.Path, bench_elf: str) -> dict:
    objects = sorted(str(p) for p in lib_dir.glob("*.o"))
    program = read_program(prefix + "objdump", objects)
    step_path = reach(program, STEP_FUNCTIONS)
    lut_bytes = sum(program.data_sizes[d] for d in step_path.data if d in program.data_sizes)
    code_bytes = sum(fn.size for fn in program.functions.values())
    frames = read_stack_frames(lib_dir)
    result = section_totals(prefix + "size", objects)
    result.update({
        "lut_bytes": lut_bytes,
        "code_bytes": code_bytes,
        "step_code_bytes": sum(program.functions[f].size for f in step_path.functions),
        "lut_plus_code_bytes": lut_bytes + code_bytes,
    })
    result.update(measure_laws(bench_elf, prefix + "objdump"))
    result["stack_bytes"] = {
        name: {"self": frames[name], "worst_case": worst_stack(program, frames, name)}
        for name in LAW_STEPS}
    result["goals"] = goals(result)
    return result


def profile_ram(image: str) -> dict:
    """The bytes the board image reserves for the profile's knots, and how many of them
    (knots, bytes) a PROFILE_SECONDS profile takes at each knot spacing."""
    with open(image, "rb") as f:
        symbols = ELFFile(f).get_section_by_name(".symtab")
        (symbol,) = [s for s in symbols.iter_symbols() if s.name == PROFILE_SYMBOL]
        reserved = symbol["st_size"]
    knot_bytes = 2
    used = {ticks: PROFILE_SECONDS * 1000 // ticks for ticks in PROFILE_KNOT_TICKS}
    return {"bytes": reserved, "capacity_knots": reserved // knot_bytes,
            "seconds": PROFILE_SECONDS,
            "knots_for_seconds": {str(t): n for t, n in used.items()},
            "bytes_for_seconds": {str(t): n * knot_bytes for t, n in used.items()}}


def goals(result: dict) -> dict[str, dict]:
    """Each budget with its limit, the measured value (the worst step over the ticks) and
    whether it is met."""
    out = {}
    for law, limit in GOAL_STEP_INSTRUCTIONS.items():
        worst = result["step_instructions_range"][law][1]
        out[f"{law}_step_instructions"] = {"limit": limit, "worst": worst, "met": worst <= limit}
    value = result["lut_plus_code_bytes"]
    out["lut_plus_code_bytes"] = {"limit": GOAL_LUT_PLUS_CODE, "value": value,
                                  "met": value <= GOAL_LUT_PLUS_CODE}
    return out


def print_summary(r: dict) -> None:
    print(f"core: text {r['text']}  data {r['data']}  bss {r['bss']} bytes")
    print(f"      code {r['code_bytes']} (step path {r['step_code_bytes']})  "
          f"LUT {r['lut_bytes']}  LUT+code {r['lut_plus_code_bytes']} bytes")
    print("instructions per step (single; min-max over "
          f"{MEASURED_TICKS} ticks; model cycles):")
    for law, n in r["step_instructions"].items():
        low, high = r["step_instructions_range"][law]
        print(f"  {law:13s} {n:4d}  {low}-{high}  ~{r['step_cycles_model'][law]}")
    print("LUT calls: " + ", ".join(f"{k} {v}" for k, v in r["lut_instructions"].items()))
    low, high = r["reference_instructions"]
    print(f"reference (traj_seq_eval, once a tick; a cooling preview adds one): {low}-{high}")
    print("stack: " + ", ".join(f"{k} {v['self']} self / {v['worst_case']} worst"
                                for k, v in r["stack_bytes"].items()))
    if "profile_ram" in r:
        ram = r["profile_ram"]
        print(f"feed-forward profile: {ram['bytes']} bytes of .bss for "
              f"{ram['capacity_knots']} knots; a {ram['seconds']} s profile takes "
              + ", ".join(f"{ram['bytes_for_seconds'][t]} bytes ({n} knots) at {t} ms"
                          for t, n in ram["knots_for_seconds"].items()))
    for goal, g in r["goals"].items():
        print(f"goal {goal}: {g.get('worst', g.get('value'))} <= {g['limit']}: "
              f"{'met' if g['met'] else 'MISSED'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--prefix", default="arm-none-eabi-")
    parser.add_argument("--lib-dir", type=pathlib.Path, required=True)
    parser.add_argument("--bench", required=True)
    parser.add_argument("--out", type=pathlib.Path, required=True)
    parser.add_argument("--image", help="the board image (the profile's RAM)")
    args = parser.parse_args()
    result = measure(args.prefix, args.lib_dir, args.bench)
    if args.image:
        result["profile_ram"] = profile_ram(args.image)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print_summary(result)
    print(f"wrote {args.out}")
    missed = [name for name, g in result["goals"].items() if not g["met"]]
    if missed:
        sys.exit("missed: " + ", ".join(missed))


if __name__ == "__main__":
    main()
