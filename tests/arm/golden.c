// Golden-vector harness shared by the host and Cortex-M4 builds (bit-exactness test)
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include <stdint.h>       // int32_t, uint32_t, INT32_MIN/MAX
#include "golden.h"       // golden_write, enum golden_status
#include "law_configs.h"  // TDESMC_PAPER, TDESMC_FILTERED, LSMC_FIG2, PID_PSO
#include "lut.h"          // tanh_q16, sech2_q16
#include "traj.h"         // traj_move_quintic, traj_eval, traj_seq_*
#include "../c/xorshift32.h" // xorshift32_next: the same inputs on the host and the target

// Outputs are buffered so that the target makes few semihosting calls.
enum { OUT_WORDS = 1024 };
static int32_t out_buf[OUT_WORDS];
static size_t out_len;
static enum golden_status out_status = GOLDEN_OK;

static void out_flush(void)
{
    if (out_len > 0 && out_status == GOLDEN_OK
        && golden_write(out_buf, out_len * sizeof(out_buf[0])) != 0)
        out_status = GOLDEN_WRITE_FAILED;
    out_len = 0;
}

static void emit(int32_t value)
{
    out_buf[out_len++] = value;
    if (out_len == OUT_WORDS)
        out_flush();
}

static uint32_t rng_state = 0x2545f491u;

static uint32_t rng_u32(void)
{
    return xorshift32_next(&rng_state);
}

static int32_t rng_i32(void)
{
    return (int32_t)rng_u32();
}

// Uniform-ish in [-span, span] for 0 < span < 2^30.
static int32_t rng_symmetric(int32_t span)
{
    return (int32_t)(rng_u32() % (2u * (uint32_t)span + 1u)) - span;
}

static const int32_t EDGE_VALUES[] = {
    0, 1, -1, INT32_MIN, INT32_MIN + 1, INT32_MAX, INT32_MAX - 1,
    8 << 16, -(8 << 16), (8 << 16) - 1, (8 << 16) + 1, 1 << 16, -(1 << 16),
    1023, 1024, 1025, 511, 512, 513, 128 << 16, -(128 << 16), 0x7fff, -0x8000,
};
enum { EDGE_COUNT = sizeof(EDGE_VALUES) / sizeof(EDGE_VALUES[0]) };

static void emit_lut(int32_t x)
{
    emit(tanh_q16(x));
    emit(sech2_q16(x));
}

// Edge cases, a sweep across the table range and beyond, random inputs near and far.
static void run_lut(void)
{
    for (unsigned i = 0; i < EDGE_COUNT; i++)
        emit_lut(EDGE_VALUES[i]);
    for (int32_t x = -9 * 65536; x <= 9 * 65536; x += 263)
        emit_lut(x);
    for (unsigned i = 0; i < 2048; i++) {
        emit_lut(rng_symmetric(9 * 65536));
        emit_lut(rng_i32());
    }
}

static void emit_point(const struct traj_point *p)
{
    emit(p->angle);
    emit(p->velocity);
    emit(p->accel);
}

static void emit_move(const struct traj_move *m)
{
    emit(m->from);
    emit(m->delta);
    emit(m->velocity_scale);
    emit(m->accel_scale);
    const uint32_t ticks[] = { 0u, 1u, m->ticks / 4u, m->ticks / 2u, m->ticks - 1u,
                               m->ticks, m->ticks + 1u, UINT32_MAX };
    struct traj_point p;
    for (unsigned i = 0; i < sizeof(ticks) / sizeof(ticks[0]); i++) {
        traj_eval(m, ticks[i], &p);
        emit_point(&p);
    }
    for (unsigned i = 0; i < 8; i++) {
        traj_eval(m, (m->ticks > 0) ? rng_u32() % m->ticks : 0u, &p);
        emit_point(&p);
    }
}

struct move_case {
    int32_t from, to;
    uint32_t ticks;
};

// Moves from the presets to the saturating extremes, then random ones.
static void run_traj(void)
{
    static const struct move_case cases[] = {
        { 20 << 16, 40 << 16, 10000u }, { 0, 20 << 16, 3u }, { 0, 20 << 16, 1u },
        { 5 << 16, 5 << 16, 100u },     { 0, 30 << 16, 0u }, { INT32_MIN, INT32_MAX, 10u },
        { INT32_MAX, INT32_MIN, 7u },   { -(100 << 16), 100 << 16, UINT32_MAX },
        { INT32_MAX, INT32_MAX, 5u },   { 40 << 16, 20 << 16, 35u },
    };
    struct traj_move m;
    for (unsigned i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        traj_move_quintic(&m, cases[i].from, cases[i].to, cases[i].ticks);
        emit_move(&m);
    }
    for (unsigned i = 0; i < 16; i++) {
        // Separate statements: argument evaluation order differs between compilers.
        int32_t from = rng_i32();
        int32_t to = rng_i32();
        traj_move_quintic(&m, from, to, rng_u32() % 100000u + 1u);
        emit_move(&m);
    }
    traj_move_hold(&m, 12 << 16, 50u);
    emit_move(&m);
    traj_move_step(&m, -(3 << 16));
    emit_move(&m);

    struct traj_seq seq;
    struct traj_point p;
    for (int speed = TRAJ_LOW; speed <= TRAJ_HIGH; speed++) {
        traj_seq_paper(&seq, (enum traj_speed)speed);
        uint32_t total = traj_seq_ticks(&seq);
        emit((int32_t)total);
        for (uint32_t tick = 0; tick <= total + 64u; tick += total / 64u + 1u) {
            traj_seq_eval(&seq, tick, &p);
            emit_point(&p);
        }
    }
}

// One law behind a common face, so that one driver feeds every law the same inputs.
struct law {
    void *state;
    void (*reset)(void *state, q16_t angle, q16_t u);
    q16_t (*step)(void *state, const struct traj_point *ref, q16_t angle);
    const struct ctrl_signals *sig;
};

static void tdesmc_reset_law(void *c, q16_t angle, q16_t u) { tdesmc_reset(c, angle, u); }
static void lsmc_reset_law(void *c, q16_t angle, q16_t u) { lsmc_reset(c, angle, u); }
static void pid_reset_law(void *c, q16_t angle, q16_t u) { pid_reset(c, angle, u); }

static q16_t tdesmc_step_law(void *c, const struct traj_point *ref, q16_t angle)
{
    return tdesmc_step(c, ref, angle);
}

static q16_t lsmc_step_law(void *c, const struct traj_point *ref, q16_t angle)
{
    return lsmc_step(c, ref, angle);
}

static q16_t pid_step_law(void *c, const struct traj_point *ref, q16_t angle)
{
    return pid_step(c, ref, angle);
}

enum { LAW_STEPS = 1500, GLITCH_PERIOD = 128, RANDOM_REF_FROM = 1200 };

// A crude plant so that stretches run unsaturated: the angle relaxes towards
// 10 deg + 20 deg/A * u with a 64-tick time constant. Sensor noise is +-0.02 deg;
// every GLITCH_PERIOD ticks the sensor reports an edge value instead, and the
// last ticks take random references so that every clamp is exercised.
static void drive_law(const struct law *law)
{
    struct traj_seq seq;
    traj_seq_paper(&seq, TRAJ_HIGH);
    int64_t plant = 20 << 16;
    q16_t u = 65536;
    law->reset(law->state, (q16_t)plant, u);
    for (uint32_t k = 0; k < LAW_STEPS; k++) {
        struct traj_point ref;
        traj_seq_eval(&seq, 4u * k, &ref);
        if (k >= RANDOM_REF_FROM) {
            ref.angle = rng_i32();
            ref.velocity = rng_i32();
            ref.accel = rng_i32();
        }
        q16_t angle = sat_i32(plant + rng_symmetric(1311));
        if (k % GLITCH_PERIOD == GLITCH_PERIOD - 1u)
            angle = EDGE_VALUES[(k / GLITCH_PERIOD) % EDGE_COUNT];
        u = law->step(law->state, &ref, angle);
        plant += ((10 << 16) + (int64_t)u * 20 - plant) / 64;
        const struct ctrl_signals *sig = law->sig;
        emit(u);
        emit(sig->angle_filtered);
        emit(sig->error);
        emit(sig->error_rate);
        emit(sig->surface);
        emit(sig->accel_delayed);
        emit(sig->eta_hat);
        emit(sig->u);
    }
}

// Out-of-range fields everywhere, which the init functions must clamp.
static const struct tdesmc_config TDESMC_EXTREME = {
    .est = { .prefilter_order = 9, .prefilter_alpha = INT32_MAX, .delay = 99 },
    .tde = { .mbar = INT32_MAX, .eta_alpha = -5, .limit = { .u_max = INT32_MAX, .slew_max = -1 } },
    .lambda1 = INT32_MAX,
    .lambda2 = -7,
    .k = INT32_MAX,
};

static const struct pid_config PID_EXTREME = {
    .est = { .prefilter_order = 0, .prefilter_alpha = 0, .delay = 0 },
    .kp = INT32_MAX,
    .ki = INT32_MAX,
    .kd = INT32_MAX,
    .deriv_alpha = INT32_MIN,
    .limit = { .u_max = INT32_MAX, .slew_max = 1 },
};

static void run_laws(void)
{
    static struct tdesmc tdesmc;
    static struct lsmc lsmc;
    static struct pid pid;
    const struct law tdesmc_law = { &tdesmc, tdesmc_reset_law, tdesmc_step_law, &tdesmc.sig };
    const struct law lsmc_law = { &lsmc, lsmc_reset_law, lsmc_step_law, &lsmc.sig };
    const struct law pid_law = { &pid, pid_reset_law, pid_step_law, &pid.sig };

    const struct tdesmc_config *tdesmc_configs[] = { &TDESMC_PAPER, &TDESMC_FILTERED,
                                                     &TDESMC_EXTREME };
    for (unsigned i = 0; i < sizeof(tdesmc_configs) / sizeof(tdesmc_configs[0]); i++) {
        tdesmc_init(&tdesmc, tdesmc_configs[i]);
        drive_law(&tdesmc_law);
    }
    lsmc_init(&lsmc, &LSMC_FIG2);
    drive_law(&lsmc_law);
    pid_init(&pid, &PID_PSO);
    drive_law(&pid_law);
    pid_init(&pid, &PID_EXTREME);
    drive_law(&pid_law);
}

enum golden_status golden_run(void)
{
    run_lut();
    run_traj();
    run_laws();
    out_flush();
    return out_status;
}
