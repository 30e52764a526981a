// Fixed-point types and the saturating, once-rounding arithmetic used by every law
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_FIXMATH_H
#define SMACTL_FIXMATH_H

#include <stdint.h> // int32_t, int64_t, INT32_MIN/MAX

// Formats, one per quantity (see docs/fixed-point.md for the reasoning):
//   q16_t  Q16.16  angle [deg], velocity [deg/s], current [A], gains
//   q24_t  Q8.24   filtered angle inside the estimator [deg], |x| < 128
//   q8_t   Q24.8   acceleration [deg/s^2]; Q16.16 would overflow at 32768
//   q31_t  Q0.31   fractions in [-1, 1): m-bar, filter coefficients
//   q15_t  Q0.15   lookup-table entries
typedef int32_t q16_t;
typedef int32_t q24_t;
typedef int32_t q8_t;
typedef int32_t q31_t;
typedef int16_t q15_t;

static const q16_t Q16_ONE = 65536;
static const q31_t Q31_MAX = INT32_MAX;

// Saturate a 64-bit intermediate to int32.
// Scaling and Overflow: none; values outside int32 clamp to INT32_MIN/MAX.
static inline int32_t sat_i32(int64_t x)
{
    if (x > INT32_MAX)
        return INT32_MAX;
    if (x < INT32_MIN)
        return INT32_MIN;
    return (int32_t)x;
}

// Arithmetic right shift of a 64-bit value by n (1..62), rounding half up.
// Scaling and Overflow: the result has n fewer fractional bits. |x| must stay
// below 2^63 - 2^(n-1); every caller feeds products of two int32 (< 2^62).
static inline int64_t rshift_round_i64(int64_t x, unsigned n)
{
    return (x + ((int64_t)1 << (n - 1u))) >> n;
}

// Product of two fixed-point numbers, rounded once and saturated.
// Scaling and Overflow: the result has fa + fb - shift fractional bits, where
// fa, fb are the fractional bits of a and b. The int64 product of two int32
// cannot overflow; the rounded result saturates to int32.
static inline int32_t mul_shift_sat(int32_t a, int32_t b, unsigned shift)
{
    return sat_i32(rshift_round_i64((int64_t)a * b, shift));
}

// Saturating sum and difference of two int32 values of the same format.
static inline int32_t add_sat(int32_t a, int32_t b)
{
    return sat_i32((int64_t)a + b);
}

static inline int32_t sub_sat(int32_t a, int32_t b)
{
    return sat_i32((int64_t)a - b);
}

// Clamp x into [lo, hi]; requires lo <= hi.
static inline int32_t clamp_i32(int32_t x, int32_t lo, int32_t hi)
{
    if (x < lo)
        return lo;
    if (x > hi)
        return hi;
    return x;
}

// |x| as an unsigned value: defined for INT32_MIN (gives 2^31).
static inline uint32_t abs_u32(int32_t x)
{
    return (x < 0) ? (0u - (uint32_t)x) : (uint32_t)x;
}

// Format conversions. Scaling and Overflow: widening shifts saturate,
// narrowing shifts round half up and cannot overflow.
static inline q24_t q24_from_q16(q16_t x)
{
    return sat_i32((int64_t)x * 256);
}

static inline q16_t q16_from_q24(q24_t x)
{
    return (q16_t)rshift_round_i64(x, 8u);
}

// First-order low-pass step y += alpha * (x - y), alpha in Q0.31 (0 < alpha <= 1).
// Scaling and Overflow: x and y share any format; the difference is formed in
// int64 so it cannot overflow, and the update is rounded once and saturated.
static inline int32_t lpf1_step(int32_t y, int32_t x, q31_t alpha)
{
    int64_t diff = (int64_t)x - y;
    return sat_i32((int64_t)y + rshift_round_i64(diff * alpha, 31u));
}

#endif // fixmath.h
