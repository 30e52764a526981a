// HAL: byte-stream I/O to the host (UART, USB CDC, pty or TCP)
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_HAL_SERIAL_H
#define SMACTL_HAL_SERIAL_H

#include <stdint.h> // uint8_t, uint16_t

// Copy up to max received bytes into buf without blocking; returns the count.
uint16_t hal_serial_read(uint8_t *buf, uint16_t max);

// Bytes that hal_serial_write accepts now without blocking.
uint16_t hal_serial_space(void);

// Queue n bytes for transmission; n must not exceed hal_serial_space().
void hal_serial_write(const uint8_t *buf, uint16_t n);

#endif // serial.h
