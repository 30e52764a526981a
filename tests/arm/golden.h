// Golden-vector harness shared by the host and Cortex-M4 builds (bit-exactness test)
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_GOLDEN_H
#define SMACTL_GOLDEN_H

#include <stddef.h> // size_t

// Exit status of both builds; tests/test_arm.py expects GOLDEN_OK.
enum golden_status { GOLDEN_OK = 0, GOLDEN_OPEN_FAILED = 1, GOLDEN_WRITE_FAILED = 2 };

// Provided by golden_host.c or golden_target.c: write len bytes, 0 on success.
int golden_write(const void *data, size_t len);

// Run every vector set and write all outputs as little-endian int32.
enum golden_status golden_run(void);

#endif // golden.h
