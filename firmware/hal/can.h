// HAL: classic CAN frame I/O with 11-bit identifiers
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_HAL_CAN_H
#define SMACTL_HAL_CAN_H

#include <stdint.h> // uint8_t, uint16_t

struct can_frame {
    uint16_t id; // 11-bit standard identifier
    uint8_t dlc; // 0..8
    uint8_t data[8];
};

// Take one received frame without blocking: 1 if one was copied to f, 0 if none is pending.
int hal_can_recv(struct can_frame *f);

// Queue a frame: 0 on success, -1 if the transmit queue is full (the frame is dropped).
int hal_can_send(const struct can_frame *f);

#endif // can.h
