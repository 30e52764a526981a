// Sensor, stroke, i2t, overrun and link-watchdog checks, evaluated every tick
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "safety.h"  // declarations
#include "app.h"     // dev, stats
#include "hal/adc.h" // ADC_FULL_SCALE

uint32_t safety_sensor(uint16_t code, q16_t raw)
{
    const int32_t *v = dev.params.v;
    struct safety *s = &dev.safety;
    uint32_t bits = 0;
    if (code <= v[P_ADC_RAIL_MARGIN] || code >= ADC_FULL_SCALE - v[P_ADC_RAIL_MARGIN])
        bits |= FAULT_SENSOR_RAIL;
    if (raw < v[P_ANGLE_VALID_MIN] || raw > v[P_ANGLE_VALID_MAX])
        bits |= FAULT_SENSOR_RANGE;
    if (s->have_prev && abs_u32(sub_sat(raw, s->prev_raw)) > (uint32_t)v[P_ANGLE_JUMP_MAX])
        bits |= FAULT_SENSOR_JUMP;
    s->prev_raw = raw;
    s->have_prev = 1;
    return bits;
}

uint32_t safety_stroke(q16_t raw)
{
    const int32_t *v = dev.params.v;
    return (raw < v[P_STROKE_MIN] || raw > v[P_STROKE_MAX]) ? FAULT_STROKE : 0u;
}

// heat += u^2 - i_cont^2 per tick, floored at zero; the fault latches at i2t_limit.
// Scaling and Overflow: u^2 in Q32.32 shifted to Q16.16 [A^2] (below 2^18 for |u| <= 2 A
// after the clamp, below 2^47 for any int32); heat accumulates in int64 [A^2 tick], and
// the limit [A^2 s], Q16.16, becomes ticks by the constant CTRL_RATE_HZ.
uint32_t safety_i2t(q16_t u)
{
    const int32_t *v = dev.params.v;
    struct safety *s = &dev.safety;
    int64_t u2 = rshift_round_i64((int64_t)u * u, 16u);
    int64_t cont2 = rshift_round_i64((int64_t)v[P_I2T_CONTINUOUS] * v[P_I2T_CONTINUOUS], 16u);
    s->heat += u2 - cont2;
    if (s->heat < 0)
        s->heat = 0;
    return s->heat >= (int64_t)v[P_I2T_LIMIT] * CTRL_RATE_HZ ? FAULT_I2T : 0u;
}

uint32_t safety_loop(uint32_t loop_us)
{
    const int32_t *v = dev.params.v;
    struct safety *s = &dev.safety;
    if (loop_us > stats.loop_max_us)
        stats.loop_max_us = loop_us;
    if (loop_us <= (uint32_t)v[P_LOOP_BUDGET_US]) {
        s->overrun_run = 0;
        return 0;
    }
    stats.overruns++;
    if (s->overrun_run < UINT16_MAX)
        s->overrun_run++;
    return (v[P_OVERRUN_LIMIT] > 0 && s->overrun_run >= v[P_OVERRUN_LIMIT]) ? FAULT_OVERRUN : 0u;
}

uint32_t safety_link(uint32_t tick, int active)
{
    int32_t timeout = dev.params.v[P_LINK_TIMEOUT_MS];
    if (!active || timeout == 0)
        return 0;
    return tick - dev.safety.last_rx_tick > (uint32_t)timeout ? FAULT_LINK_LOST : 0u;
}
