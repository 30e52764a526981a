// Little-endian field access for frame payloads and CAN data
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_WIRE_H
#define SMACTL_WIRE_H

#include <stdint.h> // fixed-width types

static inline uint8_t get_u8(const uint8_t *p)
{
    return p[0];
}

static inline uint16_t get_u16(const uint8_t *p)
{
    return (uint16_t)(p[0] | (p[1] << 8));
}

static inline uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

// Two's complement reinterpretation without implementation-defined conversion.
static inline int32_t get_i32(const uint8_t *p)
{
    uint32_t u = get_u32(p);
    return (u & 0x80000000u) ? -(int32_t)(~u) - 1 : (int32_t)u;
}

static inline int16_t get_i16(const uint8_t *p)
{
    uint16_t u = get_u16(p);
    return (int16_t)((u & 0x8000u) ? -(int32_t)(uint16_t)~u - 1 : (int32_t)u);
}

static inline void put_u8(uint8_t *p, uint8_t v)
{
    p[0] = v;
}

static inline void put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static inline void put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static inline void put_i32(uint8_t *p, int32_t v)
{
    put_u32(p, (uint32_t)v);
}

#endif // wire.h
