// Parameter writes and what they re-derive; the param_get, param_set, param_defaults commands
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "config.h"    // declarations
#include "control.h"   // control_start, control_stage
#include "hal/irq.h"   // hal_irq_save, hal_irq_restore
#include "param.h"     // param_write, param_replace, param_values
#include "period.h"    // period_now, period_last
#include "reference.h" // reference_start
#include "safety.h"    // safety_sensor_restart
#include "state.h"     // state_get

// With the tick masked, right after the write of index (-1: all): what must change in the
// same step. Returns whether the laws are to be rebuilt.
static int restart_dependents(int index)
{
    int running = state_get() == STATE_RUNNING;
    const struct period_record *last = period_last();
    if (index < 0 || index == P_ADC_ZERO_CODE || index == P_ADC_ZERO_ANGLE
        || index == P_ADC_DEG_PER_COUNT)
        safety_sensor_restart(); // a new calibration moves the angle: not a sensor jump
    if (index == P_LAW && running) {
        control_start(last->angle, last->u, last->ffwd); // bumpless switch to the new law
        return 0;
    }
    if (index == P_MODE && running) {
        // The new mode's reference starts where the old one was, so theta_d does not
        // jump to the measured angle while, e.g., a stream's first setpoint is due.
        reference_start(period_now() + 1u, last->theta_d, last->u);
        if (param_values()[P_MODE] != MODE_OPENLOOP)
            control_start(last->angle, last->u, last->ffwd);
        return 0;
    }
    return !(index == P_MODE || index == P_TELEM_SIGNALS || index == P_TELEM_DECIMATION
             || index == P_LINK_TIMEOUT_MS || index == P_STREAM_UNDERRUN
             || index == P_CAN_HEARTBEAT_MS || index == P_CAN_TELEM_MS); // read where used
}

// The value and the restarts are one step for the tick; the rebuild, which divides,
// comes after, outside the lock.
enum error_code config_write(int index, uint8_t type, int32_t value)
{
    irqstatus_t flag = hal_irq_save();
    int32_t old = index >= 0 && index < PARAM_COUNT ? param_values()[index] : 0;
    enum error_code err = param_write(index, type, value, state_get() == STATE_RUNNING);
    int rebuild = err == ERR_OK && param_values()[index] != old && restart_dependents(index);
    hal_irq_restore(flag);
    if (rebuild)
        control_stage();
    return err;
}

enum error_code config_replace(const int32_t set[PARAM_COUNT])
{
    irqstatus_t flag = hal_irq_save();
    enum error_code err = param_replace(set);
    int rebuild = err == ERR_OK && restart_dependents(-1);
    hal_irq_restore(flag);
    if (rebuild)
        control_stage();
    return err;
}

enum error_code cmd_param_get(const struct args_param_get *a, struct reply *r)
{
    int index = param_find(a->id);
    if (index < 0)
        return ERR_UNKNOWN_PARAM;
    reply_param_get(r, param_table[index].type, param_values()[index]);
    return ERR_OK;
}

enum error_code cmd_param_set(const struct args_param_set *a, struct reply *r)
{
    (void)r;
    return config_write(param_find(a->id), a->type, a->value);
}

enum error_code cmd_param_defaults(struct reply *r)
{
    (void)r;
    if (state_get() == STATE_RUNNING)
        return ERR_NOT_WHILE_RUNNING;
    int32_t set[PARAM_COUNT];
    param_defaults(set);
    return config_replace(set);
}
