// COBS encoder and validating decoder, compatible with the Python cobs package
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include <string.h> // memcpy
#include "cobs.h"   // declarations

#if __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "cobs_encode numbers a word's bytes in little-endian order"
#endif

// A block holds at most 254 data bytes (code 0xFF, no zero implied after it).
enum { BLOCK_MAX = 0xFF };

// Which bytes of w are zero, as bits 0-3 (bit k: byte k). On a core with the DSP
// extension (Cortex-M4), USUB8 of 0 less each byte sets its GE flag exactly when the
// byte is zero (no borrow), and the flags read back as APSR bits 16-19: three
// instructions. Elsewhere the sum sets a byte's top bit if its low seven bits are not
// all zero, without a carry out of the byte; the product gathers the four top bits into
// bits 28-31 (no two partial products overlap).
static inline uint32_t zero_bytes(uint32_t w)
{
#if defined(__ARM_FEATURE_DSP)
    uint32_t diff, apsr;
    __asm__("usub8 %0, %2, %3\n\tmrs %1, apsr" : "=&r"(diff), "=r"(apsr) : "r"(0u), "r"(w)
            : "cc");
    (void)diff;
    return (apsr >> 16) & 0xFu;
#else
    uint32_t top = ~(((w & 0x7F7F7F7Fu) + 0x7F7F7F7Fu) | w) & 0x80808080u;
    return (top * 0x00204081u) >> 28;
#endif
}

// zero_links[m]: for the word whose zero bytes are m, each zero but the last replaced
// by the distance to the next one (its COBS code); the last waits for the next zero.
static const uint32_t zero_links[16] = {
    0x00000000u, 0x00000000u, 0x00000000u, 0x00000001u, 0x00000000u, 0x00000002u,
    0x00000100u, 0x00000101u, 0x00000000u, 0x00000003u, 0x00000200u, 0x00000201u,
    0x00010000u, 0x00010002u, 0x00010100u, 0x00010101u,
};

// The output is the input one byte on, each zero replaced by the distance to the next
// zero (or the end). While no block can fill up, four bytes at a time: the word's own
// zeros take their codes from zero_links, its first zero closes the open block and its
// last opens the next. Telemetry words are about half zero bytes, which a byte loop (or
// a loop over the zeros) pays for one by one.
uint16_t cobs_encode(const uint8_t *in, uint16_t n, uint8_t *out)
{
    uint32_t len = 1, code_at = 0, left = n;
    if (left < BLOCK_MAX - 1u) {
        for (; left >= 4u; left -= 4u, in += 4, len += 4u) {
            uint32_t w;
            memcpy(&w, in, sizeof w);
            uint32_t zeros = zero_bytes(w);
            if (zeros != 0u) {
                w |= zero_links[zeros];
                uint32_t first = len + (uint32_t)__builtin_ctz(zeros);
                out[code_at] = (uint8_t)(first - code_at);
                code_at = len + 31u - (uint32_t)__builtin_clz(zeros);
            }
            memcpy(out + len, &w, sizeof w);
        }
    }
    for (; left > 0u; left--) {
        uint8_t b = *in++;
        if (b == 0u) {
            out[code_at] = (uint8_t)(len - code_at);
            code_at = len++;
            continue;
        }
        out[len++] = b;
        if (len - code_at == BLOCK_MAX && left > 1u) { // a full block at the end just closes
            out[code_at] = BLOCK_MAX;
            code_at = len++;
        }
    }
    out[code_at] = (uint8_t)(len - code_at);
    return (uint16_t)len;
}

int cobs_decode(const uint8_t *in, uint16_t n, uint8_t *out)
{
    uint16_t i = 0, o = 0;
    while (i < n) {
        uint8_t code = in[i++];
        if (code == 0 || (uint16_t)(i + code - 1u) > n)
            return -1;
        for (uint8_t k = 1; k < code; k++) {
            if (in[i] == 0)
                return -1;
            out[o++] = in[i++];
        }
        if (code != 0xFF && i < n)
            out[o++] = 0;
    }
    return o;
}
