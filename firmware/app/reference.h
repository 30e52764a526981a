// Reference generation for each mode: hold, on-board trajectory queue, host stream, open loop
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_REFERENCE_H
#define SMACTL_REFERENCE_H

#include <stdint.h>          // uint32_t
#include "generated/proto.h" // enum error_code
#include "traj.h"            // struct traj_point

void reference_init(void);

// The hold setpoint, from any source (serial hold, CAN setpoint): refused with
// ERR_OUT_OF_STROKE, and the old one kept, unless it lies in [stroke_min, stroke_max].
enum error_code reference_set_hold(q16_t angle);

// Enter the current mode at tick from rest at angle: trajectories restart, the stream
// holds the angle until its first setpoint, the open-loop target is current. The poll,
// with the tick masked.
void reference_start(uint32_t tick, q16_t angle, q16_t current);

// The reference at tick for the closed-loop modes, under the parameter values v
// (param_values). Sets *underrun when the stream ran dry.
void reference_eval(const int32_t *v, uint32_t tick, struct traj_point *out, int *underrun);

// The reference the law tracks: ref (reference_eval's at tick) with the cooling preview
// of ref_preview applied on an on-board trajectory (traj_seq_preview); other modes as is.
void reference_tracked(const int32_t *v, uint32_t tick, struct traj_point *ref);

// Whether the current mode's reference has begun to play by tick, which reference_eval
// has evaluated: mode traj since its queue's start (a queue not empty), mode stream since
// the first setpoint played after the mode began; *elapsed is the ticks since (0 at the
// first). Hold, open loop and the ticks before return 0.
int reference_elapsed(const int32_t *v, uint32_t tick, uint32_t *elapsed);

// The open-loop current target [A] (mode openloop).
q16_t reference_open_loop(void);

// Whether stream setpoints are buffered (CAN heartbeat flags).
int reference_stream_pending(void);

#endif // reference.h
