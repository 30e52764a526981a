"""Call graph of Arm objects built with -ffunction-sections, read from objdump -t -dr.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

Every function sits in its own .text.<name> section, so each relocation in it is
something the function calls or reads. Used by check_integer_only.py and size.py.
"""

import dataclasses
import functools
import re
import subprocess
from collections import deque

SYMBOL_RE = re.compile(r"^[0-9a-f]{8} (.{7}) (\S+)\t([0-9a-f]+) (\S+)$")
SECTION_RE = re.compile(r"^Disassembly of section (\S+):$")
FUNCTION_RE = re.compile(r"^[0-9a-f]+ <(\S+)>:$")
INSTRUCTION_RE = re.compile(r"^\s+[0-9a-f]+:\t[0-9a-f ]+\t(\S+)")
RELOCATION_RE = re.compile(r"^\s+[0-9a-f]+: (R_ARM_\w+)\t(\S+?)(?:[+-]0x[0-9a-f]+)?$")


@dataclasses.dataclass
class Function:
    name: str
    section: str
    size: int
    mnemonics: list[str] = dataclasses.field(default_factory=list)
    references: set[str] = dataclasses.field(default_factory=set)  # symbols or section names


@dataclasses.dataclass
class Program:
    functions: dict[str, Function]
    data_sizes: dict[str, int]  # defined data objects -> bytes

    @functools.cached_property
    def functions_by_section(self) -> dict[str, list[str]]:
        by_section: dict[str, list[str]] = {}
        for fn in self.functions.values():
            by_section.setdefault(fn.section, []).append(fn.name)
        return by_section

    def referenced(self, name: str) -> list[str]:
        """What name refers to, with a section reference replaced by its functions."""
        return [symbol for ref in sorted(self.functions[name].references)
                for symbol in self.functions_by_section.get(ref, [ref])]

    def callees(self, name: str) -> list[str]:
        return [symbol for symbol in self.referenced(name) if symbol in self.functions]


def read_program(objdump: str, objects: list[str]) -> Program:
    """Functions and data of all objects by name; literal-pool words are not instructions."""
    listing = subprocess.run([objdump, "-t", "-dr", *objects], check=True, capture_output=True,
                             text=True).stdout
    program = Program({}, {})
    current: Function | None = None
    for line in listing.splitlines():
        if match := SYMBOL_RE.match(line):
            flags, section, size, name = match[1], match[2], int(match[3], 16), match[4]
            if flags[6] == "F" and section != "*UND*":
                program.functions[name] = Function(name, section, size)
            elif flags[6] == "O" and section != "*UND*":
                program.data_sizes[name] = size
        elif SECTION_RE.match(line):
            current = None
        elif match := FUNCTION_RE.match(line):
            current = program.functions.get(match[1])
        elif current is None:
            continue
        elif match := RELOCATION_RE.match(line):
            current.references.add(match[2])
        elif (match := INSTRUCTION_RE.match(line)) and not match[1].startswith("."):
            current.mnemonics.append(match[1])
    return program


@dataclasses.dataclass
class Reach:
    functions: dict[str, list[str]]  # reachable function -> call chain from a root
    data: set[str]                   # data objects those functions read
    externals: dict[str, list[str]]  # symbol defined in none of the objects -> chain


def reach(program: Program, roots: list[str]) -> Reach:
    """Breadth-first walk from roots through everything their code refers to."""
    missing = [root for root in roots if root not in program.functions]
    if missing:
        raise KeyError(f"root functions not found in the objects: {', '.join(missing)}")
    result = Reach({root: [root] for root in roots}, set(), {})
    queue = deque(roots)
    while queue:
        caller = queue.popleft()
        chain = result.functions[caller]
        for symbol in program.referenced(caller):
            if symbol in result.functions or symbol in result.externals:
                continue
            if symbol in program.functions:
                result.functions[symbol] = [*chain, symbol]
                queue.append(symbol)
            elif symbol in program.data_sizes or symbol.startswith("."):
                result.data.add(symbol)  # a named object or a local constant section
            else:
                result.externals[symbol] = [*chain, symbol]
    return result


LISTING_RE = re.compile(r"^\s+([0-9a-f]+):\t[0-9a-f ]+\t(\S+)\s*(.*)$")


def read_instructions(objdump: str, elf: str) -> dict[int, tuple[str, str]]:
    """Mnemonic and operands of every instruction of a linked image, by address."""
    listing = subprocess.run([objdump, "-d", elf], check=True, capture_output=True,
                             text=True).stdout
    return {int(m[1], 16): (m[2], m[3]) for m in map(LISTING_RE.match, listing.splitlines())
            if m and not m[2].startswith(".")}
