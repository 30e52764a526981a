// The 1 kHz control tick, the background poll and the serial command path, the port's faults
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "app.h"          // declarations
#include "canbus.h"       // canbus_*
#include "control.h"      // control_*
#include "ffwd_play.h"    // ffwd_play_*
#include "hal/adc.h"      // hal_adc_sample
#include "hal/clock.h"    // hal_clock_us
#include "hal/dac.h"      // hal_dac_write, DAC_FULL_SCALE
#include "hal/irq.h"      // hal_irq_save, hal_irq_restore
#include "hal/serial.h"   // hal_serial_read
#include "hal/watchdog.h" // hal_watchdog_feed
#include "io.h"           // io_adc_angle, io_dac_code
#include "link.h"         // link_*
#include "param.h"        // param_init, param_values
#include "param_store.h"  // param_store_*
#include "period.h"       // period_*
#include "reference.h"    // reference_*
#include "safety.h"       // safety_*
#include "state.h"        // state_*
#include "telemetry.h"    // telemetry_*

// Device time and telemetry sequence at start-up. The wrap test build (sitl_wrap) starts
// them just before 2^32 so that a short run crosses both wraps.
#ifndef APP_TICK_START
#define APP_TICK_START 0u
#endif

void app_init(void)
{
    period_init(APP_TICK_START);
    state_init();
    safety_init(APP_TICK_START);
    telemetry_init(APP_TICK_START);
    reference_init();
    ffwd_play_init();
    control_init();
    canbus_init();
    link_init();
    param_store_init();
    param_init();
    if (param_store_load() != ERR_OK) // a stored set stages the laws itself
        control_stage();
    control_take_staged();
}

// A command in the poll, not under the lock: each module masks the tick only where it
// changes what the tick uses, and does its heavy work (law builds, divides, flash) outside.
static void execute(const struct link_command *cmd)
{
    struct reply r = { .buf = cmd->reply, .len = 0 };
    enum error_code status = command_dispatch(cmd->msg, cmd->payload, cmd->n, &r);
    link_answer(cmd, status, period_now(), r.len);
}

void app_receive(const uint8_t *buf, uint16_t n)
{
    while (n > 0) {
        enum link_event event;
        struct link_command cmd;
        uint16_t used = link_receive(buf, n, &event, &cmd);
        buf += used;
        n = (uint16_t)(n - used);
        if (event != LINK_NOTHING)
            safety_note_rx(period_now());
        if (event == LINK_COMMAND)
            execute(&cmd);
    }
}

void app_poll(void)
{
    uint8_t buf[64];
    uint16_t n;
    while ((n = hal_serial_read(buf, sizeof buf)) > 0)
        app_receive(buf, n);
    canbus_poll();
}

static uint16_t zero_current_code(void)
{
    const int32_t *v = param_values();
    return io_dac_code(0, v[P_DAC_ZERO_CODE], v[P_DAC_COUNTS_PER_AMP], DAC_FULL_SCALE);
}

void app_hardware_fault(uint32_t cause)
{
    irqstatus_t flag = hal_irq_save(); // from the poll too: the latch and the write together
    state_hardware_fault(cause);
    hal_dac_write(zero_current_code());
    hal_irq_restore(flag);
}

void app_io_fault(uint32_t cause)
{
    state_hardware_fault(cause);
}

// Output of a running device for this tick, before the protective checks, and the
// feed-forward current in it (*ffwd, 0 in open loop).
static q16_t running_output(const int32_t *v, uint32_t tick, q16_t angle_raw, q16_t u_prev,
                            struct ctrl_signals *sig, struct traj_point *ref, q16_t *ffwd,
                            uint32_t *faults)
{
    if (v[P_MODE] == MODE_OPENLOOP)
        return control_open_loop(reference_open_loop(), u_prev);
    int underrun = 0;
    reference_eval(v, tick, ref, &underrun);
    if (underrun && v[P_STREAM_UNDERRUN] == STREAM_UNDERRUN_FAULT)
        *faults |= FAULT_STREAM_UNDERRUN;
    struct traj_point tracked = *ref; // telemetry keeps the reference itself
    reference_tracked(v, tick, &tracked);
    *ffwd = ffwd_play_current(v, tick);
    return control_step(&tracked, angle_raw, *ffwd, sig);
}

void app_tick(void)
{
    const int32_t *v = param_values();
    uint32_t start = hal_clock_us(), tick;
    // The last tick's values until this tick's replace them: u_prev and loop_us are read
    // before they are written.
    struct period_record *rec = period_begin(start, &tick);
    if (control_take_staged() && state_get() == STATE_RUNNING)
        control_start(rec->angle, rec->u, rec->ffwd); // bumplessly, from the last tick's
    uint32_t faults = safety_loop(v, rec->loop_us);
    rec->adc = hal_adc_sample();
    rec->angle_raw = io_adc_angle(rec->adc, v[P_ADC_ZERO_CODE], v[P_ADC_ZERO_ANGLE],
                                 v[P_ADC_DEG_PER_COUNT]);
    faults |= safety_sensor(v, rec->adc, rec->angle_raw);
    enum dev_state state = state_get(); // after the sample: a converter may have failed
    faults |= safety_link(v, tick, state == STATE_ARMED || state == STATE_RUNNING);

    struct ctrl_signals sig = { .angle_filtered = rec->angle_raw };
    struct traj_point ref = { .angle = rec->angle_raw };
    q16_t u = 0, ffwd = 0;
    if (state == STATE_RUNNING) {
        u = running_output(v, tick, rec->angle_raw, rec->u, &sig, &ref, &ffwd, &faults);
        faults |= safety_stroke(v, rec->angle_raw);
    }
    faults |= safety_i2t(v, u);
    if (faults) {
        state_fault(faults);
        state = STATE_FAULT;
    }
    if (state != STATE_RUNNING)
        u = 0;
    rec->u = u;
    rec->ffwd = state == STATE_RUNNING ? ffwd : 0;
    rec->theta_d = ref.angle;
    rec->angle = sig.angle_filtered;
    rec->dac = io_dac_code(u, v[P_DAC_ZERO_CODE], v[P_DAC_COUNTS_PER_AMP], DAC_FULL_SCALE);
    hal_dac_write(rec->dac);

    uint32_t fault; // after the write, which may have failed (app_io_fault)
    enum dev_state reported = state_report(&fault);
    const int32_t signals[SIG_COUNT] = {
        [SIG_THETA_D] = ref.angle, [SIG_THETA] = sig.angle_filtered,
        [SIG_THETA_RAW] = rec->angle_raw, [SIG_E] = sig.error, [SIG_E_DOT] = sig.error_rate,
        [SIG_S] = sig.surface, [SIG_U] = u, [SIG_ETA_HAT] = sig.eta_hat,
        [SIG_STATE] = (int32_t)reported, [SIG_MODE] = v[P_MODE], [SIG_FAULT] = (int32_t)fault,
        [SIG_LOOP_US] = (int32_t)rec->loop_us, [SIG_ADC] = rec->adc, [SIG_DAC] = rec->dac,
        [SIG_FFWD] = rec->ffwd,
    };
    telemetry_tick(v, tick, signals);
    canbus_tick(v, signals);
    hal_watchdog_feed();
    rec->loop_us = hal_clock_us() - start;
}
