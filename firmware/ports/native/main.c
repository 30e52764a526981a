// SITL: the unmodified firmware app, the native HAL and a plant in one process
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#define _POSIX_C_SOURCE 200809L
#include <errno.h>        // errno for the scheduling report
#include <sched.h>        // sched_setscheduler, SCHED_FIFO
#include <signal.h>       // sigaction, SIGTERM, SIGINT
#include <stdio.h>        // printf, fopen
#include <stdlib.h>       // strtoull, exit
#include <string.h>       // strcmp, strerror
#include <sys/mman.h>     // mlockall
#include "app.h"          // dev (for the trace)
#include "hal/tick.h"     // app_init, app_poll, app_tick
#include "native.h"       // the native HAL's set-up calls

static volatile sig_atomic_t stop_requested;

static void on_signal(int sig)
{
    (void)sig;
    stop_requested = 1;
}

static const char usage[] =
    "usage: sitl [--uart pty|tcp:PORT|none] [--can pty] [--lockstep|--realtime] [--ticks N]\n"
    "            [--seed S] (--plant-params FILE | --external-plant unix:PATH|tcp:PORT)\n"
    "            [--nvm FILE] [--inject kind@tick:value]... [--record FILE] [--replay FILE]\n"
    "            [--trace FILE] [--sched-fifo PRIO]\n";

static void fail(const char *what)
{
    fprintf(stderr, "sitl: %s\n%s", what, usage);
    exit(2);
}

// A whole decimal number in [0, max], or a clear error: arguments are untrusted.
static uint64_t number_or_fail(const char *text, uint64_t max)
{
    char *end;
    errno = 0;
    unsigned long long value = strtoull(text, &end, 10);
    if (errno || end == text || *end != '\0' || text[0] == '-' || value > max)
        fail("bad number");
    return value;
}

// Real-time mode on a Linux PC (platform notes): SCHED_FIFO and locked memory keep
// the 1 ms wake-ups prompt. Without the privilege the loop still runs, and says so.
static void request_realtime(int priority)
{
    struct sched_param sp = { .sched_priority = priority };
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
        printf("SCHED_FIFO refused: %s\n", strerror(errno));
        return;
    }
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
        printf("mlockall refused: %s\n", strerror(errno));
    printf("SCHED_FIFO %d\n", priority);
}

static FILE *open_or_fail(const char *path, const char *mode)
{
    FILE *f = fopen(path, mode);
    if (!f)
        fail("cannot open file");
    return f;
}

int main(int argc, char **argv)
{
    const char *uart = "pty", *can = NULL, *params = NULL, *external = NULL, *nvm = NULL;
    int lockstep = 1;
    uint32_t ticks = 0;
    uint64_t seed = 1;
    int fifo_priority = 0;
    FILE *trace = NULL, *record = NULL, *replay = NULL;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--lockstep") || !strcmp(a, "--realtime")) {
            lockstep = !strcmp(a, "--lockstep");
            continue;
        }
        if (!v)
            fail("missing option value");
        i++;
        if (!strcmp(a, "--uart"))
            uart = v;
        else if (!strcmp(a, "--can"))
            can = v;
        else if (!strcmp(a, "--ticks"))
            ticks = (uint32_t)number_or_fail(v, UINT32_MAX);
        else if (!strcmp(a, "--seed"))
            seed = number_or_fail(v, UINT64_MAX);
        else if (!strcmp(a, "--plant-params"))
            params = v;
        else if (!strcmp(a, "--external-plant"))
            external = v;
        else if (!strcmp(a, "--sched-fifo"))
            fifo_priority = (int)number_or_fail(v, 99);
        else if (!strcmp(a, "--nvm"))
            nvm = v;
        else if (!strcmp(a, "--inject")) {
            if (native_inject_add(v) != 0)
                fail("bad --inject, want kind@tick:value with kind adc, adc_offset or stall");
        } else if (!strcmp(a, "--record"))
            record = open_or_fail(v, "w");
        else if (!strcmp(a, "--replay"))
            replay = open_or_fail(v, "r");
        else if (!strcmp(a, "--trace"))
            trace = open_or_fail(v, "w");
        else
            fail("unknown option");
    }
    if (!strcmp(uart, "pty")) {
        if (native_serial_open_pty() != 0)
            fail("cannot open the UART pty");
    } else if (!strncmp(uart, "tcp:", 4)) {
        if (native_serial_open_tcp((uint16_t)number_or_fail(uart + 4, UINT16_MAX)) != 0)
            fail("cannot listen on 127.0.0.1");
    } else if (strcmp(uart, "none") != 0) {
        fail("bad --uart");
    }
    if (can && (strcmp(can, "pty") != 0 || native_can_open_pty() != 0))
        fail("cannot open the CAN pty");
    if (external ? native_plant_open_external(external) != 0
                 : !params || native_plant_open_sim(params, seed) != 0)
        fail(external ? "cannot reach the external plant" : "bad or missing --plant-params");
    if (native_nvm_open(nvm) != 0)
        fail("cannot open the --nvm file");
    if (record)
        native_serial_record(record);
    if (replay)
        native_serial_replay(replay);

    struct sigaction sa = { .sa_handler = on_signal };
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);
    if (fifo_priority > 0 && !lockstep)
        request_realtime(fifo_priority);
    printf("SITL ready %s\n", lockstep ? "lockstep" : "realtime");
    fflush(stdout);

    native_clock_init(lockstep);
    app_init();
    for (uint32_t tick = 1; !stop_requested && (ticks == 0 || tick <= ticks); tick++) {
        native_clock_begin_tick(tick);
        native_inject_apply(tick);
        if (native_plant_step(tick) != 0) {
            fprintf(stderr, "sitl: external plant closed at tick %u\n", tick);
            break;
        }
        native_serial_poll(tick);
        native_can_poll();
        uint32_t feeds = native_watchdog_feeds();
        app_poll();
        app_tick();
        if (native_watchdog_feeds() == feeds) {
            fprintf(stderr, "sitl: watchdog not fed at tick %u\n", tick);
            return 3;
        }
        native_serial_flush();
        if (trace)
            fprintf(trace, "%u %u %u %d\n", tick, dev.adc, dev.dac, dev.u);
        if (!lockstep)
            native_clock_sleep_until_next();
    }
    native_plant_close();
    if (trace)
        fclose(trace);
    if (record)
        fclose(record);
    return 0;
}
