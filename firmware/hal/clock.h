// HAL: the monotonic device clock
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_HAL_CLOCK_H
#define SMACTL_HAL_CLOCK_H

#include <stdint.h> // uint32_t

// Microseconds since an arbitrary origin; wraps modulo 2^32, never goes back.
uint32_t hal_clock_us(void);

#endif // clock.h
