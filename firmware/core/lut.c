// tanh and sech^2 by table lookup with linear interpolation
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "lut.h" // tables, q16_t

// Interpolate a Q15 table whose step is 2^-step_log2 on an input |x| in Q16.16.
// Scaling and Overflow: the result is Q16.16; beyond the last entry it holds the
// last entry. The slope term is at most 2^16 * 2^15, so int32 cannot overflow.
static inline q16_t lut_interp_q16(const q15_t *table, uint32_t last_index,
                                   uint32_t ax, unsigned step_log2)
{
    unsigned frac_bits = 16u - step_log2;
    uint32_t index = ax >> frac_bits;
    if (index >= last_index)
        return (q16_t)table[last_index] * 2;
    int32_t frac = (int32_t)(ax & ((1u << frac_bits) - 1u));
    int32_t base = table[index];
    int32_t slope = (int32_t)table[index + 1u] - base;
    // Q15 -> Q16 is one extra bit, so the product drops frac_bits - 1.
    unsigned shift = frac_bits - 1u;
    int32_t delta = (slope * frac + (1 << (shift - 1u))) >> shift;
    return base * 2 + delta;
}

q16_t tanh_q16(q16_t x)
{
    q16_t y = lut_interp_q16(tanh_table_q15, TANH_LUT_LEN - 1, abs_u32(x), 6u);
    return (x < 0) ? -y : y;
}

q16_t sech2_q16(q16_t x)
{
    return lut_interp_q16(sech2_table_q15, SECH2_LUT_LEN - 1, abs_u32(x), 7u);
}
