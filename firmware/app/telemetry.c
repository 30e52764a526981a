// Telemetry frames: seq, tick, dropped count, mask, then the selected signals
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include <string.h>    // memcpy
#include "telemetry.h" // declarations
#include "link.h"      // link_send_frame, FRAME_HEADER
#include "owner.h"     // TICK_OWNED

#if __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "telemetry_tick copies each int32 as its little-endian wire bytes"
#endif

_Static_assert(MSG_TELEMETRY_FIXED % 4 == 0, "the signals follow the header word-aligned");

struct telemetry {
    uint32_t seq;            // frames attempted, sent or dropped
    uint16_t countdown;      // ticks to the next frame
    uint32_t sent, dropped;
};

TICK_OWNED static struct telemetry telem;

void telemetry_init(uint32_t seq)
{
    telem = (struct telemetry){ .seq = seq };
}

uint32_t telemetry_sent(void)
{
    return telem.sent;
}

uint32_t telemetry_dropped(void)
{
    return telem.dropped;
}

void telemetry_tick(const int32_t *v, uint32_t tick, const int32_t sig[SIG_COUNT])
{
    uint32_t mask = (uint32_t)v[P_TELEM_SIGNALS];
    if (mask == 0 || !period_due(&telem.countdown, v[P_TELEM_DECIMATION]))
        return;
    // The frame, built in place, its payload word-aligned (then the stores are words).
    uint32_t words[1 + MSG_TELEMETRY_FIXED / 4 + SIG_COUNT + 1];
    uint8_t *p = (uint8_t *)&words[1], *f = p - FRAME_HEADER;
    uint8_t n = MSG_TELEMETRY_FIXED;
    uint32_t m = mask & ((1u << SIG_COUNT) - 1u);
    if (m == (1u << SIG_COUNT) - 1u) {
        // All of them (the worst case): a copy of known size and alignment, which the
        // compiler does in line, four words per load and store multiple.
        memcpy(&words[1 + MSG_TELEMETRY_FIXED / 4], sig, SIG_COUNT * sizeof sig[0]);
        n = (uint8_t)(n + SIG_COUNT * sizeof sig[0]);
        m = 0;
    }
    // Each run of consecutive selected signals in one copy.
    while (m != 0u) {
        uint32_t first = (uint32_t)__builtin_ctz(m);
        uint32_t run = (uint32_t)__builtin_ctz(~(m >> first)); // m >> first has a zero above
        memcpy(p + n, &sig[first], run * sizeof sig[0]);
        n = (uint8_t)(n + run * sizeof sig[0]);
        m &= ~(((1u << run) - 1u) << first);
    }
    f[0] = (uint8_t)telem.seq;
    f[1] = MSG_TELEMETRY;
    msg_telemetry_put(p, telem.seq, tick, telem.dropped, mask);
    if (link_send_frame(f, n) == 0)
        telem.sent++;
    else
        telem.dropped++;
    telem.seq++;
}
