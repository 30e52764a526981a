// The control period: device time, what the last tick measured and applied, period jitter
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_PERIOD_H
#define SMACTL_PERIOD_H

#include <stdint.h>  // fixed-width types
#include "fixmath.h" // q16_t

// What one tick measured and applied; the tick records it at its end.
struct period_record {
    q16_t angle_raw;   // the sample [deg]
    q16_t angle;       // filtered angle [deg] (raw while not running)
    q16_t u;           // current applied [A]
    q16_t ffwd;        // the feed-forward profile's current in it [A]
    q16_t theta_d;     // reference [deg]
    uint16_t adc, dac; // converter codes
    uint32_t loop_us;  // duration of the tick's work [us]
};

// Device time starts at tick (the number of the tick before the first).
void period_init(uint32_t tick);

// Device time [ms]: the number of the last tick begun.
uint32_t period_now(void);

// The tick, at its start, with the device clock [us] for the jitter statistics: the new
// tick's number into *tick, and the record, which holds the last tick's values until
// this tick writes its own over them (each field after its last read of the old one).
struct period_record *period_begin(uint32_t start_us, uint32_t *tick);

// The last tick's record (zero before the first). The poll reads it with the tick masked
// when it needs several fields of one tick.
const struct period_record *period_last(void);

#endif // period.h
