// HAL: the 1 kHz control tick and the background poll, both called by the port
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_HAL_TICK_H
#define SMACTL_HAL_TICK_H

// The port calls app_init once, then every millisecond app_poll (drain the byte stream and
// CAN receive queues) followed by app_tick (one control period). A port whose tick is an
// interrupt calls app_tick from it and app_poll from its idle loop.
void app_init(void);
void app_poll(void);
void app_tick(void);

#endif // tick.h
