// Deliberately bad step functions: tests/test_arm.py checks that the checker rejects them
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include <stdint.h> // int32_t, int64_t

int32_t bad_step_calls_divider(int64_t num, int64_t den);
int32_t bad_step_hardware_divide(int32_t num, int32_t den);
int32_t bad_step_uses_double(int32_t x);

// A helper one call away, so that only a recursive walk finds __aeabi_ldivmod.
__attribute__((noinline)) static int32_t ratio(int64_t num, int64_t den)
{
    return (int32_t)(num / den);
}

int32_t bad_step_calls_divider(int64_t num, int64_t den)
{
    return ratio(num, den) + 1;
}

// The Cortex-M4 divides 32-bit values in hardware (sdiv), without any library call.
int32_t bad_step_hardware_divide(int32_t num, int32_t den)
{
    return num / den;
}

int32_t bad_step_uses_double(int32_t x)
{
    return (int32_t)((double)x * 0.5);
}
