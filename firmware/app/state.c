// The state machine DISARMED -> ARMED -> RUNNING, the latched FAULT, and its commands
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "state.h" // declarations
#include "app.h"   // dev
#include "hal/dac.h"  // hal_dac_write
#include "hal/irq.h"  // hal_irq_save, hal_irq_restore
#include "hal/tick.h" // app_hardware_fault, enum hw_cause
#include "io.h"       // io_dac_code

void app_fault(uint32_t bits)
{
    dev.fault |= bits;
    dev.state = STATE_FAULT;
}

void app_hardware_fault(uint32_t cause)
{
    // Also called from the poll (a CAN bus-off seen on receive): the tick must not
    // interleave with these read-modify-writes. The lock nests.
    irqstatus_t flag = hal_irq_save();
    const int32_t *v = dev.params.v;
    dev.hw_cause |= cause;
    app_fault(FAULT_HARDWARE);
    dev.u = 0;
    dev.dac = io_dac_code(0, v[P_DAC_ZERO_CODE], v[P_DAC_COUNTS_PER_AMP]);
    hal_dac_write(dev.dac);
    hal_irq_restore(flag);
}

// The law from rest at the measured angle with no current, as configured by the writes
// before it; the reference from the next tick.
static void start_afresh(void)
{
    app_apply_param_changes();
    control_start(dev.angle_raw, 0);
    reference_start(dev.tick + 1u, dev.angle_raw);
}

enum error_code state_request(enum state_action action)
{
    switch (action) {
    case ACTION_DISARM:
        if (dev.state == STATE_FAULT)
            return ERR_BAD_STATE;
        dev.state = STATE_DISARMED;
        return ERR_OK;
    case ACTION_ARM:
        if (dev.state != STATE_DISARMED)
            return ERR_BAD_STATE;
        dev.state = STATE_ARMED;
        return ERR_OK;
    case ACTION_RUN:
        if (dev.state != STATE_ARMED)
            return ERR_BAD_STATE;
        start_afresh();
        dev.state = STATE_RUNNING;
        return ERR_OK;
    case ACTION_STOP:
        if (dev.state != STATE_RUNNING)
            return ERR_BAD_STATE;
        dev.state = STATE_ARMED;
        return ERR_OK;
    case ACTION_CLEAR_FAULTS:
        if (dev.state != STATE_FAULT)
            return ERR_BAD_STATE;
        dev.fault = 0;
        dev.hw_cause = 0;
        dev.state = STATE_DISARMED;
        return ERR_OK;
    default:
        return ERR_BAD_ARGUMENT;
    }
}

enum error_code cmd_heartbeat(struct reply *r)
{
    reply_heartbeat(r, dev.state, dev.fault);
    return ERR_OK;
}

enum error_code cmd_arm(struct reply *r)
{
    (void)r;
    return state_request(ACTION_ARM);
}

enum error_code cmd_disarm(struct reply *r)
{
    (void)r;
    return state_request(ACTION_DISARM);
}

enum error_code cmd_run(struct reply *r)
{
    (void)r;
    return state_request(ACTION_RUN);
}

enum error_code cmd_stop(struct reply *r)
{
    (void)r;
    return state_request(ACTION_STOP);
}

// Not a CAN action: only the serial link's tuning runs need it.
enum error_code cmd_restart(struct reply *r)
{
    (void)r;
    if (dev.state != STATE_RUNNING)
        return ERR_BAD_STATE;
    start_afresh(); // between two ticks (commands run with the tick masked): no gap
    return ERR_OK;
}

enum error_code cmd_clear_faults(struct reply *r)
{
    (void)r;
    return state_request(ACTION_CLEAR_FAULTS);
}

enum error_code cmd_estop(struct reply *r)
{
    (void)r;
    app_fault(FAULT_ESTOP);
    return ERR_OK;
}
