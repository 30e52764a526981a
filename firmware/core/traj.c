// Reference trajectories: quintic moves, hold, step and the paper's presets
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "traj.h" // struct traj_move

static const int64_t Q30_ONE = (int64_t)1 << 30;
static const int64_t ACCEL_SCALE_MAX = (int64_t)1 << 30;
// The paper's periods T for the low, mid and high presets (Fig. 5).
static const uint32_t TRAJ_PAPER_PERIOD_MS[3] = { 60000u, 20000u, 6000u };

void traj_move_quintic(struct traj_move *m, q16_t from, q16_t to, uint32_t ticks)
{
    int64_t delta = (int64_t)to - from;
    int64_t rate = CTRL_RATE_HZ;
    m->from = from;
    m->delta = sat_i32(delta);
    m->ticks = ticks;
    if (ticks == 0) {
        m->inv_ticks_q48 = 0;
        m->velocity_scale = 0;
        m->accel_scale = 0;
        return;
    }
    int64_t t = ticks;
    m->inv_ticks_q48 = (((uint64_t)1 << 48) + ticks / 2u) / ticks;
    int64_t velocity = (delta * rate) / t;
    m->velocity_scale = sat_i32(velocity);
    // Two steps, so t^2 never forms; the clamp keeps traj_eval's product in int64.
    int64_t accel = (velocity * rate) / t;
    m->accel_scale = (q16_t)((accel > ACCEL_SCALE_MAX) ? ACCEL_SCALE_MAX
                             : ((accel < -ACCEL_SCALE_MAX) ? -ACCEL_SCALE_MAX : accel));
}

void traj_move_hold(struct traj_move *m, q16_t at, uint32_t ticks)
{
    traj_move_quintic(m, at, at, ticks);
}

void traj_move_step(struct traj_move *m, q16_t to)
{
    traj_move_quintic(m, to, to, 0);
}

void traj_eval(const struct traj_move *m, uint32_t tick, struct traj_point *out)
{
    if (tick >= m->ticks) {
        out->angle = add_sat(m->from, m->delta);
        out->velocity = 0;
        out->accel = 0;
        return;
    }
    // tick < ticks < 2^32 and inv_ticks within half a unit of 2^48 / ticks: the product
    // stays within 2^48 (1 + 2^-17), so tau, and each Q2.30 value below but the two
    // wider ones, fits int32, and their products are single 32 x 32 -> 64 multiplies.
    int32_t tau = (int32_t)(((uint64_t)tick * m->inv_ticks_q48) >> 18);
    int32_t tau2 = (int32_t)rshift_round_i64((int64_t)tau * tau, 30u);
    int32_t one_minus = (int32_t)Q30_ONE - tau;
    // p = tau^3 (10 - 15 tau + 6 tau^2); p' = 30 tau^2 (1 - tau)^2;
    // p'' = 60 tau (1 - tau)(1 - 2 tau). All Q2.30 (|p'| <= 1.875, |p''| <= 5.78): the
    // bracket of p (<= 10) and p'' need int64.
    int32_t tau3 = (int32_t)rshift_round_i64((int64_t)tau2 * tau, 30u);
    int32_t p = (int32_t)rshift_round_i64(
        tau3 * (10 * Q30_ONE - 15 * (int64_t)tau + 6 * (int64_t)tau2), 30u);
    int32_t om2 = (int32_t)rshift_round_i64((int64_t)one_minus * one_minus, 30u);
    int32_t dp = 30 * (int32_t)rshift_round_i64((int64_t)tau2 * om2, 30u);
    int32_t tau_om = (int32_t)rshift_round_i64((int64_t)tau * one_minus, 30u);
    // 1 - 2 tau as one_minus - tau: 2 tau could pass INT32_MAX at the move's end.
    int64_t ddp = 60 * rshift_round_i64((int64_t)tau_om * (one_minus - tau), 30u);
    out->angle = sat_i32((int64_t)m->from + rshift_round_i64((int64_t)p * m->delta, 30u));
    out->velocity = sat_i32(rshift_round_i64((int64_t)dp * m->velocity_scale, 30u));
    out->accel = sat_i32(rshift_round_i64(ddp * m->accel_scale, 38u));
}

void traj_seq_paper(struct traj_seq *seq, enum traj_speed speed)
{
    uint32_t leg = TRAJ_PAPER_PERIOD_MS[speed] / 2u;
    traj_move_quintic(&seq->moves[0], 20 * Q16_ONE, 40 * Q16_ONE, leg);
    traj_move_quintic(&seq->moves[1], 40 * Q16_ONE, 20 * Q16_ONE, leg);
    seq->count = 2;
}

uint32_t traj_seq_ticks(const struct traj_seq *seq)
{
    uint32_t total = 0;
    for (unsigned i = 0; i < seq->count; i++)
        total += seq->moves[i].ticks;
    return total;
}

void traj_seq_eval(const struct traj_seq *seq, uint32_t tick, struct traj_point *out)
{
    unsigned i = 0;
    while (i + 1u < seq->count && tick >= seq->moves[i].ticks) {
        tick -= seq->moves[i].ticks;
        i++;
    }
    traj_eval(&seq->moves[i], tick, out);
}

void traj_seq_preview(const struct traj_seq *seq, uint32_t tick, uint32_t ahead,
                      struct traj_point *ref)
{
    struct traj_point later;
    traj_seq_eval(seq, (tick > UINT32_MAX - ahead) ? UINT32_MAX : tick + ahead, &later);
    if (later.angle < ref->angle)
        *ref = later;
}
