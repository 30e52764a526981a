/* Memory layout of the bare-metal test images for QEMU mps2-an386 and Unicorn
 * Copyright (C) 2026 smactl authors
 * SPDX-License-Identifier: MIT
 *
 * Code, constants and initialised data live in SSRAM1 (RAM at 0, where the vector
 * table must be), so .data needs no copy; .bss and the stack live in SSRAM2.
 */
MEMORY
{
    SSRAM1 (rwx) : ORIGIN = 0x00000000, LENGTH = 4M
    SSRAM2 (rw)  : ORIGIN = 0x20000000, LENGTH = 2M
}

ENTRY(reset_handler)

SECTIONS
{
    .text : {
        KEEP(*(.vectors))
        *(.text .text.*)
        *(.rodata .rodata.*)
    } > SSRAM1
    .ARM.exidx : { *(.ARM.exidx*) } > SSRAM1
    .data : { *(.data .data.*) } > SSRAM1
    .bss (NOLOAD) : {
        . = ALIGN(4);
        __bss_start__ = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
        __bss_end__ = .;
    } > SSRAM2
    __stack_top__ = ORIGIN(SSRAM2) + LENGTH(SSRAM2);
}
