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
//   (the tanh table is unsigned Q0.16, see lut.h)
typedef int32_t q16_t;
typedef int32_t q24_t;
typedef int32_t q8_t;
typedef int32_t q31_t;

static const q16_t Q16_ONE = 65536;

// On an init function: it runs when a law is built, never in the tick, so it is
// compiled for size (the core's flash goal, docs/target-cost.md), not speed.
#define CORE_INIT __attribute__((cold))

// Saturate a 64-bit intermediate to int32.
// Scaling and Overflow: none; values outside int32 clamp to INT32_MIN/MAX.
// Comparing the value with its own low word is one compare of the high word on
// a 32-bit core, and a select (not a branch) keeps the result visibly 32-bit,
// so that a later widening product stays one SMULL.
static inline int32_t sat_i32(int64_t x)
{
    int32_t low = (int32_t)x; // GCC: modulo conversion, never a trap
    // x >> 63 is 0 or -1: >> of a negative value is arithmetic in GCC and Clang
    // (implementation-defined in C11 6.5.7, not undefined).
    // cppcheck-suppress [shiftNegativeLHS, shiftTooManyBitsSigned]
    int32_t rail = (int32_t)(x >> 63) ^ INT32_MAX;
    return (low == x) ? low : rail;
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
// On overflow the true result has a's sign, so the rail is chosen by a's sign; a
// select rather than a branch keeps the result visibly 32-bit, so that later
// widening products stay single SMULL instructions.
static inline int32_t add_sat(int32_t a, int32_t b)
{
    int32_t sum;
    int overflow = __builtin_add_overflow(a, b, &sum);
    return overflow ? (INT32_MAX ^ -(int32_t)(a < 0)) : sum;
}

static inline int32_t sub_sat(int32_t a, int32_t b)
{
    int32_t diff;
    int overflow = __builtin_sub_overflow(a, b, &diff);
    return overflow ? (INT32_MAX ^ -(int32_t)(a < 0)) : diff;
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

// Format conversions. Scaling and Overflow: widening clamps to the Q8.24
// range (|x| < 128) first, so the shift cannot overflow; narrowing rounds half
// up without forming x + 128, so it cannot overflow either.
static inline q24_t q24_from_q16(q16_t x)
{
    return clamp_i32(x, -(1 << 23), (1 << 23) - 1) * 256;
}

static inline q16_t q16_from_q24(q24_t x)
{
    return (x >> 8) + ((x >> 7) & 1);
}

// First-order low-pass step y += alpha * (x - y), alpha in Q0.31 (0 < alpha < 1).
// Scaling and Overflow: x and y share any format. It is evaluated as the convex
// combination ((1 - alpha) y + alpha x) in int64, which is the same integer
// (y * 2^31 shifts out exactly), needs two multiply-accumulates instead of a
// 33-bit difference times alpha, and lies between x and y, so it cannot overflow.
static inline int32_t lpf1_step(int32_t y, int32_t x, q31_t alpha)
{
    int64_t acc = (int64_t)y * (INT32_MAX - alpha + 1) + (int64_t)x * alpha;
    return (int32_t)rshift_round_i64(acc, 31u);
}

#endif // fixmath.h
