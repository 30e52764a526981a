// tanh and sech^2 from one tanh table with linear interpolation
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "lut.h" // tanh_abs_q16, one_minus_square_q16

q16_t tanh_q16(q16_t x)
{
    int32_t t = tanh_abs_q16(abs_u32(x));
    return (x < 0) ? -t : t;
}

q16_t sech2_q16(q16_t x)
{
    return one_minus_square_q16(tanh_abs_q16(abs_u32(x)));
}
