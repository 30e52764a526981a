// The state machine DISARMED -> ARMED -> RUNNING, the latched FAULT, and its commands
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "state.h"     // declarations
#include "control.h"   // control_take_staged, control_start
#include "hal/irq.h"   // hal_irq_save, hal_irq_restore
#include "owner.h"     // TICK_OWNED
#include "period.h"    // period_now, period_last
#include "reference.h" // reference_start

// The tick latches faults; the poll changes these only with the tick masked.
TICK_OWNED static uint8_t state;
TICK_OWNED static uint32_t fault;
TICK_OWNED static uint32_t hw_cause;

void state_init(void)
{
    state = STATE_DISARMED;
    fault = 0;
    hw_cause = 0;
}

enum dev_state state_get(void)
{
    return (enum dev_state)state;
}

uint32_t state_faults(void)
{
    return fault;
}

enum dev_state state_report(uint32_t *fault_word)
{
    *fault_word = fault;
    return (enum dev_state)state;
}

uint32_t state_hw_causes(void)
{
    return hw_cause;
}

// From the poll too (estop, a CAN bus-off seen on receive): the lock nests.
void state_fault(uint32_t bits)
{
    irqstatus_t flag = hal_irq_save();
    fault |= bits;
    state = STATE_FAULT;
    hal_irq_restore(flag);
}

void state_hardware_fault(uint32_t cause)
{
    irqstatus_t flag = hal_irq_save();
    hw_cause |= cause;
    state_fault(FAULT_HARDWARE);
    hal_irq_restore(flag);
}

// The law from rest at the measured angle with no current, as configured by the writes
// before it; the reference from the next tick. With the tick masked.
static void start_afresh(void)
{
    const struct period_record *last = period_last();
    control_take_staged();
    control_start(last->angle_raw, 0, 0);
    reference_start(period_now() + 1u, last->angle_raw, 0);
}

// from: the state the action leaves; to: the state it enters.
static enum error_code change(uint8_t from, uint8_t to)
{
    if (state != from)
        return ERR_BAD_STATE;
    if (to == STATE_RUNNING)
        start_afresh();
    state = to;
    return ERR_OK;
}

static enum error_code request_locked(enum set_state_action action)
{
    switch (action) {
    case SET_STATE_DISARM:
        if (state == STATE_FAULT)
            return ERR_BAD_STATE;
        state = STATE_DISARMED;
        return ERR_OK;
    case SET_STATE_ARM:
        return change(STATE_DISARMED, STATE_ARMED);
    case SET_STATE_RUN:
        return change(STATE_ARMED, STATE_RUNNING);
    case SET_STATE_STOP:
        return change(STATE_RUNNING, STATE_ARMED);
    case SET_STATE_CLEAR_FAULTS: // the i2t heat stays: a hot wire is still hot
        if (state != STATE_FAULT)
            return ERR_BAD_STATE;
        fault = 0;
        hw_cause = 0;
        state = STATE_DISARMED;
        return ERR_OK;
    default:
        return ERR_BAD_ARGUMENT;
    }
}

// The tick may latch a fault between a check and a change: both under the lock.
enum error_code state_request(enum set_state_action action)
{
    irqstatus_t flag = hal_irq_save();
    enum error_code err = request_locked(action);
    hal_irq_restore(flag);
    return err;
}

enum error_code cmd_heartbeat(struct reply *r)
{
    irqstatus_t flag = hal_irq_save(); // state and fault of one tick
    uint8_t s = state;
    uint32_t f = fault;
    hal_irq_restore(flag);
    reply_heartbeat(r, s, f);
    return ERR_OK;
}

enum error_code cmd_arm(struct reply *r)
{
    (void)r;
    return state_request(SET_STATE_ARM);
}

enum error_code cmd_disarm(struct reply *r)
{
    (void)r;
    return state_request(SET_STATE_DISARM);
}

enum error_code cmd_run(struct reply *r)
{
    (void)r;
    return state_request(SET_STATE_RUN);
}

enum error_code cmd_stop(struct reply *r)
{
    (void)r;
    return state_request(SET_STATE_STOP);
}

// Not a CAN action: only the serial link's tuning runs need it.
enum error_code cmd_restart(struct reply *r)
{
    (void)r;
    irqstatus_t flag = hal_irq_save(); // between two ticks: no gap
    enum error_code err = ERR_BAD_STATE;
    if (state == STATE_RUNNING) {
        start_afresh();
        err = ERR_OK;
    }
    hal_irq_restore(flag);
    return err;
}

enum error_code cmd_clear_faults(struct reply *r)
{
    (void)r;
    return state_request(SET_STATE_CLEAR_FAULTS);
}

enum error_code cmd_estop(struct reply *r)
{
    (void)r;
    state_fault(FAULT_ESTOP);
    return ERR_OK;
}
