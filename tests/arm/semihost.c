// Arm semihosting calls used by the bare-metal test images (QEMU -semihosting)
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include <stdint.h>   // uintptr_t
#include <string.h>   // strlen
#include "semihost.h" // declarations

// Operation numbers and constants from the Arm semihosting specification.
enum {
    SYS_OPEN = 0x01,
    SYS_CLOSE = 0x02,
    SYS_WRITE = 0x05,
    SYS_EXIT_EXTENDED = 0x20,
    OPEN_MODE_WB = 5, // fopen mode "wb"
};
static const uintptr_t ADP_STOPPED_APPLICATION_EXIT = 0x20026;

// The debugger (here QEMU) services bkpt 0xAB: r0 = operation, r1 = argument block.
static int semihost_call(int op, const uintptr_t *args)
{
    register int r0 __asm__("r0") = op;
    register const uintptr_t *r1 __asm__("r1") = args;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

int semihost_open_write(const char *path)
{
    const uintptr_t args[3] = { (uintptr_t)path, OPEN_MODE_WB, strlen(path) };
    return semihost_call(SYS_OPEN, args);
}

int semihost_write(int handle, const void *data, size_t len)
{
    const uintptr_t args[3] = { (uintptr_t)handle, (uintptr_t)data, len };
    return semihost_call(SYS_WRITE, args); // bytes not written
}

void semihost_close(int handle)
{
    const uintptr_t args[1] = { (uintptr_t)handle };
    semihost_call(SYS_CLOSE, args);
}

_Noreturn void semihost_exit(int status)
{
    const uintptr_t args[2] = { ADP_STOPPED_APPLICATION_EXIT, (uintptr_t)status };
    semihost_call(SYS_EXIT_EXTENDED, args);
    for (;;) {
    }
}
