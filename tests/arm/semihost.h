// Arm semihosting calls used by the bare-metal test images (QEMU -semihosting)
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_SEMIHOST_H
#define SMACTL_SEMIHOST_H

#include <stddef.h> // size_t

// Open a host file for binary writing; returns a handle, or -1 on failure.
int semihost_open_write(const char *path);

// Write len bytes; returns 0 when all of them were written.
int semihost_write(int handle, const void *data, size_t len);

void semihost_close(int handle);

// End the emulation; QEMU exits with status (SYS_EXIT_EXTENDED, so any code survives).
_Noreturn void semihost_exit(int status);

#endif // semihost.h
