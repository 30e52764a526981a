"""RAM of the firmware's feed-forward profile on the STM32F405 image (make size).

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

The player (firmware/app/ffwd_play.c) reserves its knots statically; this reads their
array and the profile's header from the board image's symbol table and prints what a
60 s profile of each knot spacing costs of them. Usage: ffwd_ram.py [ELF]
"""

import math
import pathlib
import sys

from elftools.elf.elffile import ELFFile

ROOT = pathlib.Path(__file__).resolve().parents[2]
ELF = ROOT / "build" / "stm32f4" / "smactl.elf"
KNOT_TICKS = (16, 32)  # FFWD_SHIFT_MIN..FFWD_SHIFT_MAX of firmware/core/ffwd.h
KNOT_BYTES = 2         # int16
PROFILE_S = 60


def object_sizes(elf_path: pathlib.Path, names: tuple[str, ...]) -> dict[str, int]:
    """The sizes of the named data objects of ffwd_play.c, from the image's symbols."""
    with open(elf_path, "rb") as f:
        symbols = ELFFile(f).get_section_by_name(".symtab").iter_symbols()
        sizes = {s.name: s["st_size"] for s in symbols
                 if s.name in names and s["st_info"]["type"] == "STT_OBJECT"}
    missing = set(names) - sizes.keys()
    if missing:
        sys.exit(f"{elf_path}: no {', '.join(sorted(missing))}: is ffwd_play.c linked?")
    return sizes


def main(argv: list[str]) -> int:
    elf = pathlib.Path(argv[0]) if argv else ELF
    sizes = object_sizes(elf, ("knots", "profile"))
    capacity = sizes["knots"] // KNOT_BYTES
    print(f"feed-forward profile (smactl.elf): {sizes['knots'] + sizes['profile']} B RAM "
          f"reserved ({capacity} knots of {KNOT_BYTES} B, header {sizes['profile']} B; "
          f"{capacity * KNOT_TICKS[0] / 1000:g} s at {KNOT_TICKS[0]} ms)")
    for ticks in KNOT_TICKS:
        knots = math.ceil(PROFILE_S * 1000 / ticks) + 1  # a knot at 0 and one at the end
        print(f"  a {PROFILE_S} s profile at {ticks} ms: {knots} knots, "
              f"{knots * KNOT_BYTES} B")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
