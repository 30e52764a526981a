// Hold, trajectory and stream references, and the commands that feed them
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "reference.h" // declarations
#include "hal/irq.h"   // hal_irq_save, hal_irq_restore
#include "owner.h"     // TICK_OWNED, POLL_OWNED
#include "param.h"     // param_values
#include "period.h"    // period_now

_Static_assert((STREAM_BUFFER & (STREAM_BUFFER - 1)) == 0, "the stream ring is masked");
_Static_assert((int)TRAJ_QUEUE == (int)TRAJ_SEQ_MAX, "the schema's queue is the core's sequence");
_Static_assert((int)TRAJ_PRESET_LOW == (int)TRAJ_LOW && (int)TRAJ_PRESET_MID == (int)TRAJ_MID
                   && (int)TRAJ_PRESET_HIGH == (int)TRAJ_HIGH,
               "the schema's preset speeds are the core's");

// The stream ring's playback position: the tick takes setpoints, the poll appends.
struct stream_cursor {
    uint32_t first_tick; // device tick of the oldest buffered setpoint
    uint16_t head;       // ring index of the oldest
    uint16_t count;
    uint8_t primed;      // a setpoint has been played since the mode started
    uint32_t start_tick; // the device tick of the first, once primed
    q16_t last[2];       // the last two played setpoints, for rate and acceleration
};

POLL_OWNED static q16_t hold;            // hold setpoint [deg]
POLL_OWNED static struct traj_seq queue; // on-board moves
POLL_OWNED static uint32_t traj_start;   // device tick at which playback began
POLL_OWNED static q16_t open_loop;       // open-loop current target [A]
POLL_OWNED static q16_t stream[STREAM_BUFFER]; // ring of setpoints [deg]
TICK_OWNED static struct stream_cursor cursor;

void reference_init(void)
{
    hold = 0;
    queue = (struct traj_seq){ 0 };
    traj_start = 0;
    open_loop = 0;
    cursor = (struct stream_cursor){ 0 };
}

void reference_start(uint32_t tick, q16_t angle, q16_t current)
{
    traj_start = tick;
    open_loop = current;
    cursor.primed = 0;
    cursor.last[0] = cursor.last[1] = angle;
}

// Drop the setpoint at the head of the stream.
static inline void stream_pop(struct stream_cursor *s)
{
    s->head = (uint16_t)((s->head + 1u) & (STREAM_BUFFER - 1u));
    s->count--;
    s->first_tick++;
}

// The stream setpoint due at tick, with rate and acceleration from its backward differences.
// Scaling and Overflow: differences of Q16.16 angles, times 1000 (Q16.16 deg/s) and 10^6
// shifted to Q24.8 (deg/s^2), each formed in int64 and saturated.
static int stream_eval(uint32_t tick, struct traj_point *out)
{
    struct stream_cursor *s = &cursor;
    // Setpoints whose tick has passed (the stream started while not running) are skipped.
    while (s->count > 0 && (int32_t)(tick - s->first_tick) > 0)
        stream_pop(s);
    int played = s->count > 0 && s->first_tick == tick;
    q16_t angle = s->last[0];
    if (played) {
        angle = stream[s->head];
        stream_pop(s);
        if (!s->primed)
            s->start_tick = tick;
        s->primed = 1;
    }
    int64_t d1 = (int64_t)angle - s->last[0];
    int64_t d2 = d1 - ((int64_t)s->last[0] - s->last[1]);
    out->angle = angle;
    out->velocity = played ? sat_i32(d1 * CTRL_RATE_HZ) : 0;
    out->accel = played ? sat_i32((d2 * CTRL_RATE_HZ * CTRL_RATE_HZ) >> 8) : 0;
    s->last[1] = s->last[0]; // unplayed, angle is last[0] already
    s->last[0] = angle;
    return !played && s->primed;
}

void reference_eval(const int32_t *v, uint32_t tick, struct traj_point *out, int *underrun)
{
    *underrun = 0;
    switch (v[P_MODE]) {
    case MODE_TRAJ:
        if (queue.count > 0) {
            traj_seq_eval(&queue, tick - traj_start, out);
            return;
        }
        break;
    case MODE_STREAM:
        *underrun = stream_eval(tick, out);
        return;
    default:
        break;
    }
    *out = (struct traj_point){ .angle = hold };
}

void reference_tracked(const int32_t *v, uint32_t tick, struct traj_point *ref)
{
    if (v[P_MODE] != MODE_TRAJ || queue.count == 0 || v[P_REF_PREVIEW] == 0)
        return;
    // Q16.16 seconds (at most 2 s, so the product fits) to control ticks, rounded.
    uint32_t ahead = ((uint32_t)v[P_REF_PREVIEW] * CTRL_RATE_HZ + 32768u) >> 16;
    traj_seq_preview(&queue, tick - traj_start, ahead, ref);
}

int reference_elapsed(const int32_t *v, uint32_t tick, uint32_t *elapsed)
{
    switch (v[P_MODE]) {
    case MODE_TRAJ:
        *elapsed = tick - traj_start;
        return queue.count > 0;
    case MODE_STREAM:
        *elapsed = tick - cursor.start_tick;
        return cursor.primed;
    default:
        *elapsed = 0;
        return 0;
    }
}

q16_t reference_open_loop(void)
{
    return open_loop;
}

int reference_stream_pending(void)
{
    return cursor.count > 0;
}

// Every setpoint source (hold and CAN setpoint, trajectory, stream) is checked here where
// it enters, so no reference can aim outside the stroke; the stroke fault stays for the
// measured angle.
static enum error_code setpoint_check(q16_t angle)
{
    const int32_t *v = param_values();
    return angle >= v[P_STROKE_MIN] && angle <= v[P_STROKE_MAX] ? ERR_OK : ERR_OUT_OF_STROKE;
}

// Both ends of every move (quintic moves do not overshoot their ends).
static enum error_code seq_check(const struct traj_seq *q)
{
    for (uint8_t i = 0; i < q->count; i++) {
        const struct traj_move *m = &q->moves[i];
        if (setpoint_check(m->from) != ERR_OK
            || setpoint_check(add_sat(m->from, m->delta)) != ERR_OK)
            return ERR_OUT_OF_STROKE;
    }
    return ERR_OK;
}

enum error_code reference_set_hold(q16_t angle)
{
    enum error_code err = setpoint_check(angle);
    if (err == ERR_OK)
        hold = angle; // one word: the tick reads it whole
    return err;
}

enum error_code cmd_hold(const struct args_hold *a, struct reply *r)
{
    (void)r;
    return reference_set_hold(a->angle);
}

enum error_code cmd_traj_clear(struct reply *r)
{
    (void)r;
    queue.count = 0;
    return ERR_OK;
}

// The preset is built (it divides) and checked before the tick is masked for the copy.
enum error_code cmd_traj_preset(const struct args_traj_preset *a, struct reply *r)
{
    POLL_OWNED static struct traj_seq preset;
    (void)r;
    if (a->speed >= TRAJ_PRESET_SPEED_COUNT)
        return ERR_BAD_ARGUMENT;
    traj_seq_paper(&preset, (enum traj_speed)a->speed);
    enum error_code err = seq_check(&preset);
    if (err != ERR_OK)
        return err;
    irqstatus_t flag = hal_irq_save();
    queue = preset;
    hal_irq_restore(flag);
    return ERR_OK;
}

enum error_code cmd_traj_append(const struct args_traj_append *a, struct reply *r)
{
    if (queue.count >= TRAJ_SEQ_MAX)
        return ERR_QUEUE_FULL;
    if (a->ticks > 3600000u)
        return ERR_BAD_ARGUMENT;
    q16_t from = hold;
    if (queue.count > 0) {
        const struct traj_move *last = &queue.moves[queue.count - 1];
        from = add_sat(last->from, last->delta);
    }
    if (setpoint_check(from) != ERR_OK || setpoint_check(a->to) != ERR_OK)
        return ERR_OUT_OF_STROKE;
    struct traj_move m;
    if (a->ticks == 0)
        traj_move_step(&m, a->to);
    else
        traj_move_quintic(&m, from, a->to, a->ticks);
    irqstatus_t flag = hal_irq_save(); // the move is whole before the tick can play it
    queue.moves[queue.count] = m;
    queue.count++;
    hal_irq_restore(flag);
    reply_traj_append(r, queue.count);
    return ERR_OK;
}

enum error_code cmd_traj_start(struct reply *r)
{
    traj_start = period_now() + 1u;
    reply_traj_start(r, traj_seq_ticks(&queue));
    return ERR_OK;
}

// Whether n setpoints from start_tick fit the buffer and continue it (or begin it in the
// future).
static enum error_code stream_fits(uint32_t start_tick, uint8_t n)
{
    const struct stream_cursor *s = &cursor;
    if (s->count + n > STREAM_BUFFER)
        return ERR_QUEUE_FULL;
    if (s->count > 0 ? start_tick != s->first_tick + s->count
                     : (int32_t)(start_tick - period_now()) <= 0)
        return ERR_STREAM_LATE;
    return ERR_OK;
}

// The buffer is checked before the angles. The tick takes setpoints from the ring, so the
// buffer is read with the tick masked, and checked again, with the append, once the angles
// have passed.
enum error_code cmd_stream(const struct args_stream *a, struct reply *r)
{
    if (a->angles_count == 0 || a->angles_count > STREAM_MAX)
        return ERR_BAD_LENGTH;
    irqstatus_t flag = hal_irq_save();
    enum error_code err = stream_fits(a->start_tick, a->angles_count);
    hal_irq_restore(flag);
    for (uint8_t i = 0; err == ERR_OK && i < a->angles_count; i++)
        err = setpoint_check(get_i32(a->angles + 4u * i));
    if (err != ERR_OK)
        return err;
    struct stream_cursor *s = &cursor;
    flag = hal_irq_save();
    err = stream_fits(a->start_tick, a->angles_count);
    if (err == ERR_OK) {
        if (s->count == 0) {
            s->first_tick = a->start_tick;
            s->head = 0;
        }
        for (uint8_t i = 0; i < a->angles_count; i++) {
            uint16_t at = (uint16_t)((s->head + s->count) & (STREAM_BUFFER - 1u));
            stream[at] = get_i32(a->angles + 4u * i);
            s->count++;
        }
    }
    uint16_t room = (uint16_t)(STREAM_BUFFER - s->count);
    hal_irq_restore(flag);
    if (err == ERR_OK)
        reply_stream(r, room);
    return err;
}

enum error_code cmd_set_current(const struct args_set_current *a, struct reply *r)
{
    (void)r;
    if (a->current < 0 || a->current > param_values()[P_I_MAX])
        return ERR_OUT_OF_RANGE;
    open_loop = a->current;
    return ERR_OK;
}
