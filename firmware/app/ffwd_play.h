// Feed-forward profile player: the profile's store, its commands and its current per tick
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_FFWD_PLAY_H
#define SMACTL_FFWD_PLAY_H

#include <stdint.h>  // uint32_t
#include "fixmath.h" // q16_t

// An empty profile of 16-tick knots.
void ffwd_play_init(void);

// The profile's current [A] at tick in a running closed-loop mode, under the parameter
// values v, after reference_eval's of the same tick: 0 unless ffwd is on and the mode
// is traj or stream (0 in mode hold); else the profile at the reference's elapsed ticks
// less hold_ticks (reference_elapsed), its first knot before that. The tick.
q16_t ffwd_play_current(const int32_t *v, uint32_t tick);

#endif // ffwd_play.h
