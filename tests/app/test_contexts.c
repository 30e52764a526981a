// Poll and tick contexts: every command and CAN frame keeps the ownership rules of owner.h
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include <stdio.h>     // printf
#include <string.h>    // memcpy
#include "app.h"       // app_init, app_poll, app_receive, app_hardware_fault
#include "cobs.h"      // cobs_encode
#include "control.h"   // control_take_staged
#include "crc.h"       // crc16_ccitt
#include "linux.h"     // linux_nvm_open
#include "param.h"     // param_values
#include "period.h"    // period_now
#include "state.h"     // state_get
#include "test_hal.h"  // test_poll_*, test_tick, test_state_*, test_can_receive

static int failures;
static uint8_t seq;

static void check(int ok, const char *what)
{
    if (!ok) {
        printf("FAIL %s\n", what);
        failures++;
    }
}

static void ticks(int n)
{
    for (int i = 0; i < n; i++)
        test_tick();
}

// One command frame through the poll's serial path; returns its ack's status.
static int command(const char *what, uint8_t msg, const uint8_t *payload, uint8_t n)
{
    uint8_t raw[FRAME_MAX], enc[FRAME_MAX + 8];
    raw[0] = ++seq;
    raw[1] = msg;
    if (n > 0)
        memcpy(raw + 2, payload, n);
    uint16_t crc = crc16_ccitt(raw, n + 2u);
    raw[n + 2] = (uint8_t)(crc >> 8);
    raw[n + 3] = (uint8_t)crc;
    uint16_t len = cobs_encode(raw, (uint16_t)(n + 4u), enc);
    enc[len++] = 0;
    test_tx_clear();
    test_poll_begin(what);
    app_receive(enc, len);
    test_poll_end();
    return test_last_ack_status();
}

static void expect_ok(const char *what, uint8_t msg, const uint8_t *payload, uint8_t n)
{
    int status = command(what, msg, payload, n);
    if (status != ERR_OK) {
        printf("FAIL %s: status %d\n", what, status);
        failures++;
    }
    ticks(3);
}

static void simple(const char *what, uint8_t msg)
{
    expect_ok(what, msg, NULL, 0);
}

static void set(const char *what, enum param_index index, int32_t value)
{
    uint8_t p[7];
    put_u16(p, param_table[index].id);
    put_u8(p + 2, param_table[index].type);
    put_i32(p + 3, value);
    expect_ok(what, CMD_PARAM_SET, p, sizeof p);
}

static void one_word(const char *what, uint8_t msg, int32_t value)
{
    uint8_t p[4];
    put_i32(p, value);
    expect_ok(what, msg, p, sizeof p);
}

static void can(const char *what, uint8_t cmd, const uint8_t data[8])
{
    struct can_frame f = { .id = can_frame_id((uint32_t)param_values()[P_CAN_NODE_ID], cmd),
                           .dlc = 8 };
    memcpy(f.data, data, 8);
    test_can_receive(&f);
    test_poll_begin(what);
    app_poll();
    test_poll_end();
    ticks(3);
}

static void stream_chunk(const char *what, uint32_t start_tick)
{
    uint8_t p[4 + 4 * STREAM_MAX];
    put_u32(p, start_tick);
    for (int i = 0; i < STREAM_MAX; i++)
        put_i32(p + 4 + 4 * i, (20 + i / 8) << 16);
    expect_ok(what, CMD_STREAM, p, sizeof p);
}

// A whole ffwd_append chunk of 0.5 A knots at offset; returns the ack's status.
static int ffwd_chunk(const char *what, uint16_t offset)
{
    uint8_t p[2 + 2 * FFWD_CHUNK];
    put_u16(p, offset);
    for (int i = 0; i < FFWD_CHUNK; i++)
        put_u16(p + 2 + 2 * i, 4096);
    int status = command(what, CMD_FFWD_APPEND, p, sizeof p);
    ticks(3);
    return status;
}

static void serial_commands(void)
{
    uint8_t p[8];
    put_u32(p, 0);
    expect_ok("identify", CMD_IDENTIFY, p, 4);
    simple("heartbeat", CMD_HEARTBEAT);
    simple("board", CMD_BOARD);
    simple("stats", CMD_STATS);
    put_u8(p, 0);
    expect_ok("loop_jitter", CMD_LOOP_JITTER, p, 1);
    put_u16(p, param_table[P_LAMBDA1].id);
    expect_ok("param_get", CMD_PARAM_GET, p, 2);
    set("telemetry on", P_TELEM_SIGNALS, (1 << SIG_COUNT) - 1);
    set("no link watchdog", P_LINK_TIMEOUT_MS, 0);
    set("a law rebuilt", P_PREFILTER_ORDER, 4);
    set("a calibration", P_ADC_ZERO_ANGLE, 1 << 16);
    simple("param_defaults", CMD_PARAM_DEFAULTS);
    set("telemetry on", P_TELEM_SIGNALS, (1 << SIG_COUNT) - 1);
    set("no link watchdog", P_LINK_TIMEOUT_MS, 0);
    simple("param_save", CMD_PARAM_SAVE);
    simple("param_load", CMD_PARAM_LOAD);
    one_word("hold", CMD_HOLD, 30 << 16);
    simple("traj_clear", CMD_TRAJ_CLEAR);
    put_u8(p, TRAJ_PRESET_MID);
    expect_ok("traj_preset", CMD_TRAJ_PRESET, p, 1);
    simple("traj_clear", CMD_TRAJ_CLEAR);
    put_i32(p, 25 << 16);
    put_u32(p + 4, 500);
    expect_ok("traj_append", CMD_TRAJ_APPEND, p, 8);
    simple("traj_start", CMD_TRAJ_START);
    put_u8(p, 16);
    put_u32(p + 1, 100);
    expect_ok("ffwd_clear", CMD_FFWD_CLEAR, p, 5);
    check(ffwd_chunk("ffwd_append", 0) == ERR_OK, "ffwd_append");
    set("the profile on", P_FFWD, FFWD_ON);
    one_word("set_current", CMD_SET_CURRENT, 1 << 15);
    simple("arm", CMD_ARM);
    simple("run", CMD_RUN);
    check(state_get() == STATE_RUNNING, "running");
    simple("restart", CMD_RESTART);
    set("a gain while running", P_LAMBDA1, 20 << 16);
    set("the law while running", P_LAW, LAW_PID);
    set("the mode while running", P_MODE, MODE_TRAJ);
    simple("traj_start while running", CMD_TRAJ_START);
    check(ffwd_chunk("ffwd_append while it plays", FFWD_CHUNK) == ERR_NOT_WHILE_RUNNING,
          "ffwd_append refused while the profile plays");
    set("the profile off while running", P_FFWD, FFWD_OFF);
    check(ffwd_chunk("ffwd_append while running, off", FFWD_CHUNK) == ERR_OK,
          "ffwd_append while running, off");
    set("the profile on while running", P_FFWD, FFWD_ON);
    set("the mode while running", P_MODE, MODE_STREAM);
    stream_chunk("stream", period_now() + 10u);
    stream_chunk("stream continued", period_now() + 10u - 3u + STREAM_MAX);
    set("the mode while running", P_MODE, MODE_OPENLOOP);
    one_word("set_current while running", CMD_SET_CURRENT, 1 << 15);
    put_u8(p, 1);
    expect_ok("loop_jitter reset", CMD_LOOP_JITTER, p, 1);
    simple("stop", CMD_STOP);
    simple("run", CMD_RUN);
    simple("estop", CMD_ESTOP);
    simple("clear_faults", CMD_CLEAR_FAULTS);
    simple("disarm", CMD_DISARM);
}

static void can_frames(void)
{
    uint8_t d[8] = { 0 };
    set("mode hold", P_MODE, MODE_HOLD);
    d[0] = SET_STATE_ARM;
    can("CAN arm", CAN_SET_STATE, d);
    d[0] = SET_STATE_RUN;
    can("CAN run", CAN_SET_STATE, d);
    check(state_get() == STATE_RUNNING, "running over CAN");
    memset(d, 0, sizeof d);
    put_i32(d, 25 << 16);
    can("CAN setpoint", CAN_SETPOINT, d);
    memset(d, 0, sizeof d);
    put_u16(d, param_table[P_LAMBDA1].id);
    can("CAN param_read", CAN_PARAM_READ, d);
    put_u8(d + 2, PT_Q16);
    put_i32(d + 4, 22 << 16);
    can("CAN param_write, a gain while running", CAN_PARAM_WRITE, d);
    put_u16(d, param_table[P_MODE].id);
    put_u8(d + 2, PT_ENUM);
    put_i32(d + 4, MODE_TRAJ);
    can("CAN param_write, the mode while running", CAN_PARAM_WRITE, d);
    memset(d, 0, sizeof d);
    can("CAN estop", CAN_ESTOP, d);
    d[0] = SET_STATE_CLEAR_FAULTS;
    can("CAN clear_faults", CAN_SET_STATE, d);
    test_poll_begin("a hardware fault seen by the poll");
    app_hardware_fault(HW_CAN);
    test_poll_end();
    ticks(3);
    check(state_get() == STATE_FAULT, "a hardware fault latched");
    simple("clear_faults", CMD_CLEAR_FAULTS);
}

int main(void)
{
    linux_nvm_open(NULL);
    app_init();
    ticks(5);
    serial_commands();
    can_frames();

    // A gain written while running reaches the law at the next tick's start, not before:
    // the poll only stages it (the ownership check above sees any write to the law itself).
    set("telemetry on", P_TELEM_SIGNALS, (1 << SIG_COUNT) - 1);
    simple("disarm", CMD_DISARM);
    simple("arm", CMD_ARM);
    simple("run", CMD_RUN);
    static struct test_state before;
    uint8_t p[7];
    put_u16(p, param_table[P_LAMBDA1].id);
    put_u8(p + 2, PT_Q16);
    put_i32(p + 3, 27 << 16);
    check(command("a gain while running", CMD_PARAM_SET, p, sizeof p) == ERR_OK, "gain written");
    check(param_values()[P_LAMBDA1] == 27 << 16, "value stored at once");
    test_state_save(&before);
    check(control_take_staged() == 1, "the law staged by the write");
    test_state_restore(&before);
    test_tick();
    check(control_take_staged() == 0, "the staged law taken over by the tick");
    check(state_get() == STATE_RUNNING, "running after the switch");

    // Telemetry (tick) and acks (poll) share the transmit buffer under the lock.
    check(test_tx_len > 0, "telemetry was sent");
    check(test_unlocked_writes == 0 && test_irq_depth == 0, "every write under the lock");
    check(test_owner_violations == 0, "the ownership rules");
    printf("contexts: failures %d, ownership violations %u\n", failures,
           (unsigned)test_owner_violations);
    return failures != 0 || test_owner_violations != 0;
}
