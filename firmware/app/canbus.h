// CAN protocol: heartbeat, estop, state requests, generic parameter access, setpoint, telemetry
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_CANBUS_H
#define SMACTL_CANBUS_H

#include <stdint.h>          // fixed-width types
#include "generated/proto.h" // SIG_COUNT

struct canbus {
    uint16_t heartbeat_countdown;
    uint16_t telem_countdown;
};

// Drain the receive queue and run each frame addressed to this node.
void canbus_poll(void);

// Cyclic frames; called every tick with this tick's signal values.
void canbus_tick(const int32_t sig[SIG_COUNT]);

#endif // canbus.h
