// Frame codec cases for tests/test_frame_codec.py: random bytes (half of them zero, as in
// telemetry) at every start alignment, encoded by the firmware's word-at-a-time COBS and
// CRC-16; the test checks each line against the host's cobs package and binascii.crc_hqx
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include <stdio.h>  // printf
#include <string.h> // memcmp
#include "cobs.h"  // cobs_encode, cobs_decode
#include "crc.h"   // crc16_ccitt
#include "xorshift32.h" // xorshift32_next

static uint32_t rng = 2463534242u;

static void hex(const uint8_t *p, unsigned n)
{
    for (unsigned i = 0; i < n; i++)
        printf("%02x", p[i]);
}

int main(void)
{
    static uint8_t buf[600 + 3], enc[620], dec[620];
    for (unsigned n = 0; n <= 600; n += n < 300 ? 1u : 37u) {
        for (unsigned offset = 0; offset < 4u; offset++) {
            uint8_t *in = buf + offset;
            unsigned zeros = xorshift32_next(&rng) % 3u; // none, about half, or all but a few
            for (unsigned i = 0; i < n; i++) {
                uint32_t r = xorshift32_next(&rng);
                int zero = zeros == 1u ? (r & 1u) != 0u : zeros == 2u ? r % 16u != 0u : 0;
                in[i] = zero ? 0u : (uint8_t)(r >> 8 | 1u);
            }
            uint16_t len = cobs_encode(in, (uint16_t)n, enc);
            int back = cobs_decode(enc, len, dec);
            printf("%u ", offset);
            hex(in, n);
            printf(" %04x ", crc16_ccitt(in, n));
            hex(enc, len);
            printf(" %d\n", back == (int)n && (n == 0 || memcmp(dec, in, n) == 0));
        }
    }
    return 0;
}
