// xorshift32 (Marsaglia 2003): test inputs that are the same on the host and the target
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef TESTS_XORSHIFT32_H
#define TESTS_XORSHIFT32_H

#include <stdint.h> // uint32_t

// The next value of the sequence held in *state (never 0).
static inline uint32_t xorshift32_next(uint32_t *state)
{
    uint32_t x = *state;
    x ^= (x << 13);
    x ^= (x >> 17);
    x ^= (x << 5);
    *state = x;
    return x;
}

#endif
