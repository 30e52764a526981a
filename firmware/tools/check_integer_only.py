"""Prove that the 1 kHz step functions use neither floating point nor division.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

In the manner of Klipper's check-software-div: walk the call graph of objects built
with -mfloat-abi=soft -ffunction-sections from the step functions and report every
soft-float or division helper, hardware divide or VFP instruction on the way, and
any call into code the walk cannot see. Init functions may divide once and are not
roots. Usage: check_integer_only.py [--objdump PATH] [--roots a,b] OBJECT...
"""

import argparse
import re
import sys

from callgraph import Program, reach, read_program

STEP_FUNCTIONS = [
    "tdesmc_step", "lsmc_step", "pid_step", "traj_eval", "traj_seq_eval",
    "tanh_q16", "sech2_q16",
]

SOFT_FLOAT = re.compile(r"^__aeabi_([fd]|u?[il]2[fd])|^__\w*[sd]f\d?$")
SOFT_DIVISION = re.compile(r"^__aeabi_\w*(div|mod)|^__\w*(div|mod)[sd]i\d$|^__udivmoddi4$")
HARDWARE_DIVISION = re.compile(r"^[su]div")
VFP_INSTRUCTION = re.compile(r"^v")  # every FPU instruction of Thumb-2 starts with v
# Library routines a step may call: memory moves and 64-bit shifts and multiplies.
HARMLESS_EXTERNALS = re.compile(
    r"^(memcpy|memmove|memset|__aeabi_mem\w+|__aeabi_l(lsl|lsr|asr|mul|cmp)|__aeabi_ulcmp)$")


def classify_symbol(symbol: str) -> str | None:
    if SOFT_FLOAT.search(symbol):
        return "soft-float helper"
    if SOFT_DIVISION.search(symbol):
        return "software division"
    return None


def instruction_problems(mnemonics: list[str], division_allowed: bool) -> list[str]:
    problems = []
    if any(VFP_INSTRUCTION.match(m) for m in mnemonics):
        problems.append("VFP instruction")
    if not division_allowed and any(HARDWARE_DIVISION.match(m) for m in mnemonics):
        problems.append("hardware divide instruction")
    return problems


def check_step_path(program: Program, roots: list[str], boundary: str | None = None) -> list[str]:
    """Violations on the call graph below roots, each with its call chain.

    Externals named with the boundary prefix (the HAL, "hal_") belong to a port and are
    checked with that port's objects, so here they end the walk without a violation.
    """
    walk = reach(program, roots)
    violations = []
    for name, chain in walk.functions.items():
        for problem in instruction_problems(program.functions[name].mnemonics, False):
            violations.append(f"{' -> '.join(chain)}: {problem}")
    for symbol, chain in walk.externals.items():
        problem = classify_symbol(symbol)
        at_boundary = boundary is not None and symbol.startswith(boundary)
        if problem is None and not HARMLESS_EXTERNALS.match(symbol) and not at_boundary:
            problem = "call outside the checked objects"
        if problem is not None:
            violations.append(f"{' -> '.join(chain)}: {problem}")
    return sorted(violations)


def check_no_float(program: Program) -> list[str]:
    """Float or double anywhere, init functions included."""
    violations = []
    for fn in program.functions.values():
        for symbol in sorted(fn.references):
            if classify_symbol(symbol) == "soft-float helper":
                violations.append(f"{fn.name} -> {symbol}: soft-float helper")
        for problem in instruction_problems(fn.mnemonics, True):
            violations.append(f"{fn.name}: {problem}")
    return sorted(violations)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("objects", nargs="+")
    parser.add_argument("--objdump", default="arm-none-eabi-objdump")
    parser.add_argument("--roots", default=",".join(STEP_FUNCTIONS))
    parser.add_argument("--boundary", help="prefix of external functions that end the walk")
    args = parser.parse_args()
    program = read_program(args.objdump, args.objects)
    roots = args.roots.split(",")
    violations = check_step_path(program, roots, args.boundary) + check_no_float(program)
    violations = sorted(set(violations))
    for violation in violations:
        print(violation, file=sys.stderr)
    if not violations:
        print(f"integer-only: {len(reach(program, roots).functions)} step-path functions clean")
    return 1 if violations else 0


if __name__ == "__main__":
    sys.exit(main())
