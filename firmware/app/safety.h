// Protective checks: sensor plausibility, stroke, i2t heating, loop overrun, link watchdog
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_SAFETY_H
#define SMACTL_SAFETY_H

#include <stdint.h>  // uint32_t, int64_t
#include "fixmath.h" // q16_t

struct safety {
    int64_t heat;           // i2t integral above the continuous rating [A^2 tick], Q16.16
    q16_t prev_raw;         // last raw angle, for the jump check
    uint8_t have_prev;
    uint16_t overrun_run;   // consecutive overruns
    uint32_t last_rx_tick;  // tick of the last valid host command (serial or CAN)
};

// Each returns the fault bits it detects (0 when all is well).
uint32_t safety_sensor(uint16_t code, q16_t raw);
uint32_t safety_stroke(q16_t raw);
// Integrates the current of this tick [A]; call once per tick with the candidate output.
uint32_t safety_i2t(q16_t u);
uint32_t safety_loop(uint32_t loop_us);
uint32_t safety_link(uint32_t tick, int active);

#endif // safety.h
