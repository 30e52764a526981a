// Minimal Cortex-M4 startup for the bare-metal test images: vectors, .bss, main, exit
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include <stdint.h>   // uint32_t, uintptr_t
#include <string.h>   // memset
#include "semihost.h" // semihost_exit

// A fault ends the run with this status rather than hanging until the timeout.
enum { FAULT_EXIT_STATUS = 0x7f };

int main(void);

// From the linker script. .data is linked where it loads, so only .bss needs work.
extern uint32_t __stack_top__, __bss_start__, __bss_end__;

void reset_handler(void);
void fault_handler(void);

void reset_handler(void)
{
    memset(&__bss_start__, 0, (size_t)((uintptr_t)&__bss_end__ - (uintptr_t)&__bss_start__));
    semihost_exit(main());
}

void fault_handler(void)
{
    semihost_exit(FAULT_EXIT_STATUS);
}

typedef void (*vector_fn)(void);

// Initial stack pointer, reset, then NMI, HardFault, MemManage, BusFault, UsageFault.
__attribute__((section(".vectors"), used)) static const vector_fn vectors[7] = {
    (vector_fn)(uintptr_t)&__stack_top__,
    reset_handler,
    fault_handler,
    fault_handler,
    fault_handler,
    fault_handler,
    fault_handler,
};
