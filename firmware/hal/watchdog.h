// HAL: the hardware watchdog, fed once per completed control tick
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_HAL_WATCHDOG_H
#define SMACTL_HAL_WATCHDOG_H

// A port resets the MCU (output off) when no feed arrives for its timeout (a few ticks).
void hal_watchdog_feed(void);

#endif // watchdog.h
