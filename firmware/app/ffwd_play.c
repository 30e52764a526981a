// Feed-forward profile: stored in int16 knots, loaded in chunks, played in step with the reference
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "ffwd_play.h" // declarations
#include "ffwd.h"      // ffwd_at, FFWD_CAPACITY, FFWD_KNOT_MAX, FFWD_SHIFT_*
#include "hal/irq.h"   // hal_irq_save, hal_irq_restore
#include "link.h"      // FRAME_HEADER
#include "owner.h"     // POLL_OWNED
#include "param.h"     // param_values
#include "reference.h" // reference_elapsed
#include "state.h"     // state_get

_Static_assert((int)FFWD_CAPACITY <= 0xFFFF, "the wire's offsets and counts are u16");
_Static_assert(FRAME_HEADER + 2 + 2 * (int)FFWD_CHUNK + 2 <= (int)FRAME_MAX,
               "a full ffwd_append fits a frame");

enum { HOLD_TICKS_MAX = 3600000 }; // an hour, the longest move (traj_append)

// What the tick reads besides the knots, written whole under the lock.
struct profile {
    uint16_t count;      // knots loaded
    uint8_t shift;       // knots lie 1 << shift ticks apart
    uint32_t hold_ticks; // reference ticks before the profile's tick 0
};

POLL_OWNED static int16_t knots[FFWD_CAPACITY];
POLL_OWNED static struct profile profile;

void ffwd_play_init(void)
{
    profile = (struct profile){ .shift = FFWD_SHIFT_MIN };
}

// Whether the tick may read the profile. Only the poll starts a run or switches ffwd on,
// so a profile the poll changes after this said no is not read until it is whole.
static int playing(void)
{
    return state_get() == STATE_RUNNING && param_values()[P_FFWD] == FFWD_ON;
}

q16_t ffwd_play_current(const int32_t *v, uint32_t tick)
{
    // A profile belongs to a timed reference: a hold is no trajectory's start, so the
    // first knot would be a constant current the hold never asked for.
    if (v[P_FFWD] != FFWD_ON || (v[P_MODE] != MODE_TRAJ && v[P_MODE] != MODE_STREAM))
        return 0;
    uint32_t elapsed, at = 0;
    if (reference_elapsed(v, tick, &elapsed) && elapsed > profile.hold_ticks)
        at = elapsed - profile.hold_ticks;
    return ffwd_at(knots, profile.count, profile.shift, at);
}

enum error_code cmd_ffwd_clear(const struct args_ffwd_clear *a, struct reply *r)
{
    uint8_t shift = FFWD_SHIFT_MIN;
    while (shift <= FFWD_SHIFT_MAX && a->knot_ticks != 1u << shift)
        shift++;
    if (shift > FFWD_SHIFT_MAX || a->hold_ticks > HOLD_TICKS_MAX)
        return ERR_BAD_ARGUMENT;
    if (playing())
        return ERR_NOT_WHILE_RUNNING;
    irqstatus_t flag = hal_irq_save();
    profile = (struct profile){ .count = 0, .shift = shift, .hold_ticks = a->hold_ticks };
    hal_irq_restore(flag);
    reply_ffwd_clear(r, FFWD_CAPACITY);
    return ERR_OK;
}

// Every knot is checked before the first is stored: an error changes nothing.
enum error_code cmd_ffwd_append(const struct args_ffwd_append *a, struct reply *r)
{
    if (a->knots_count == 0 || a->knots_count > FFWD_CHUNK)
        return ERR_BAD_LENGTH;
    if (playing())
        return ERR_NOT_WHILE_RUNNING;
    if (a->offset != profile.count)
        return ERR_BAD_ARGUMENT;
    if (profile.count + a->knots_count > FFWD_CAPACITY)
        return ERR_QUEUE_FULL;
    for (uint8_t i = 0; i < a->knots_count; i++) {
        int16_t k = get_i16(a->knots + 2u * i);
        if (k > FFWD_KNOT_MAX || k < -FFWD_KNOT_MAX)
            return ERR_OUT_OF_RANGE;
    }
    for (uint8_t i = 0; i < a->knots_count; i++)
        knots[profile.count + i] = get_i16(a->knots + 2u * i);
    irqstatus_t flag = hal_irq_save();
    profile.count = (uint16_t)(profile.count + a->knots_count);
    hal_irq_restore(flag);
    reply_ffwd_append(r, profile.count);
    return ERR_OK;
}
