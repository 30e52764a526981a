// Native port internals shared by its files (not part of the HAL)
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_NATIVE_H
#define SMACTL_NATIVE_H

#include <stdint.h> // fixed-width types
#include <stdio.h>  // FILE

// clock.c: lockstep runs on virtual time, real-time mode on CLOCK_MONOTONIC.
void native_clock_init(int lockstep);
void native_clock_begin_tick(uint32_t tick);
void native_clock_stall(uint32_t us); // the current tick's work takes us longer
void native_clock_sleep_until_next(void); // real-time mode: absolute 1 ms deadline

// pty.c: open a raw pty, print "label path"; returns the master fd or -1.
int native_pty_open(const char *label);

// serial.c: one byte stream, a pty or a TCP socket on 127.0.0.1.
int native_serial_open_pty(void);
int native_serial_open_tcp(uint16_t port);
void native_serial_record(FILE *f);
void native_serial_replay(FILE *f);
void native_serial_poll(uint32_t tick); // pull received bytes for this tick
void native_serial_flush(void);         // push queued bytes to the host

// slcan.c: CAN as an slcan (Lawicel) ASCII stream on a pty, python-can compatible.
int native_can_open_pty(void);
void native_can_poll(void);

// nvm.c: storage in a file; fault injection tears the next writes after n bytes.
int native_nvm_open(const char *path);
void native_nvm_tear_after(long n);

// plant.c: the simulated rig in-process, or an external plant in lockstep.
int native_plant_open_sim(const char *params_path, uint64_t seed);
int native_plant_open_external(const char *address);
int native_plant_step(uint32_t tick); // advance one tick under the held DAC code
void native_plant_close(void);
void native_adc_override(int32_t code, int32_t offset); // code < 0: no override

// inject.c: scheduled faults, "kind@tick[:value]".
int native_inject_add(const char *spec);
void native_inject_apply(uint32_t tick);
uint32_t native_inject_stall_us(void); // extra time the ADC conversion takes this tick

// watchdog.c
uint32_t native_watchdog_feeds(void);

#endif // native.h
