// Streamed telemetry: selected signals every telem_decimation ticks, sequenced and stamped
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_TELEMETRY_H
#define SMACTL_TELEMETRY_H

#include <stdint.h>          // fixed-width types
#include "generated/proto.h" // SIG_COUNT

struct telemetry {
    uint32_t seq;       // frames attempted, sent or dropped
    uint16_t countdown; // ticks to the next frame
};

// Called every tick with this tick's signal values.
void telemetry_tick(uint32_t tick, const int32_t sig[SIG_COUNT]);

#endif // telemetry.h
