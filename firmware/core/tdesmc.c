// Hyperbolic-tangent sliding-mode control with time-delay estimation, eq. (14)
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "tdesmc.h" // struct tdesmc
#include "gains.h"  // gain_clamp
#include "lut.h"    // tanh_sech2_q16

static const q16_t HOLD_BAND_MAX = 10 * 65536;  // [deg]
static const q16_t FF_CURRENT_MAX = 2 * 65536;  // [A]
static const q16_t FF_VELOCITY_MIN = 655;       // 0.01 deg/s
static const q16_t FF_LEAD_MAX = 10 * 65536;    // [s]
// The lead's acceleration passes a 2 Hz low-pass (1 - exp(-2 pi 2 / 1000), Q0.31): a
// streamed reference's second differences of Q16.16 angles jitter by ~11 deg/s^2 RMS,
// which times the lead would flip the feed-forward; after the filter ~0.08 deg/s^2.
static const q31_t FF_LEAD_ALPHA = 26817225;

CORE_INIT void tdesmc_init(struct tdesmc *c, const struct tdesmc_config *cfg)
{
    estimator_init(&c->est, &cfg->est);
    tde_init(&c->tde, &cfg->tde, c->est.delay);
    c->lambda1 = gain_clamp(cfg->lambda1, GAIN_RATE_MAX);
    c->lambda2 = gain_clamp(cfg->lambda2, GAIN_RATE_MAX);
    c->k = gain_clamp(cfg->k, GAIN_SLOPE_MAX);
    c->lambda1_k = clamp_i32(mul_shift_sat(c->lambda1, c->k, 16u), 0, GAIN_PRODUCT_MAX);
    c->lambda1_lambda2 = mul_shift_sat(c->lambda1, c->lambda2, 16u);
    c->hold_band = gain_clamp(cfg->hold_band, HOLD_BAND_MAX);
    c->ff_current = gain_clamp(cfg->ff_current, FF_CURRENT_MAX);
    // One division, here: h [Q16.16] / v [Q16.16] -> Q16.16; h <= 2 A and
    // v >= 0.01 deg/s keep it below 2^24.
    int64_t ff_velocity = clamp_i32(cfg->ff_velocity, FF_VELOCITY_MIN, GAIN_RATE_MAX);
    c->ff_gain = (q16_t)(((int64_t)c->ff_current * 65536) / ff_velocity);
    c->ff_lead = gain_clamp(cfg->ff_lead, FF_LEAD_MAX);
    c->ivf_gain = gain_clamp(cfg->ivf_gain, GAIN_RATE_MAX);
    c->extended = (uint8_t)((c->ff_lead != 0) || (c->ivf_gain != 0));
    c->ffwd = 0;
    tdesmc_reset(c, 0, 0);
}

void tdesmc_reset(struct tdesmc *c, q16_t angle, q16_t u)
{
    estimator_reset(&c->est, angle);
    tde_reset(&c->tde, u, c->ffwd);
    c->holding = 0;
    c->lead_accel = 0;
    c->ivf_error = 0;
    c->ivf_velocity = 0;
    c->sig = (struct ctrl_signals){ .angle_filtered = angle, .eta_hat = u, .u = u };
}

// Ideal velocity feedback (Jin, Kang & Chang, IEEE TIE 2008): z, the integral of v less
// the measured velocity, is the velocity the TDE's error has cost; v gets gain * z. v is
// integrated only while the last output was within its limits (the anti-windup), the
// velocity always, so that a fall and its stop cancel in z. z restarts from 0 in a
// reversal window and in a hold (holding is the last step's: a held step does not use v,
// and the first free step after a hold runs without the term). Out of line, and behind
// the lead's test: the paper's form keeps its registers and pays no instruction for it.
// Scaling and overflow: v Q24.8 [deg/s^2], z and velocity Q16.16 [deg/s]; the gain
// (<= 2^26) times z (< 2^31) fits int64.
static __attribute__((noinline)) q8_t ivf_step(struct tdesmc *c, q8_t v, q16_t velocity,
                                               uint8_t reversing)
{
    q16_t last = c->tde.u_applied;
    q16_t dv = sub_sat(velocity, c->ivf_velocity);
    c->ivf_velocity = velocity;
    if (c->holding | reversing) {
        c->ivf_error = 0;
        return v;
    }
    // v * 1 ms in Q16.16 deg/s: v * 0.256 = v * 274877907 / 2^30.
    q16_t v_dt = (last > 0 && last < c->tde.limit.u_max)
                 ? sat_i32(rshift_round_i64((int64_t)v * 274877907, 30u)) : 0;
    c->ivf_error = sub_sat(add_sat(c->ivf_error, v_dt), dv);
    return sat_i32((int64_t)v + rshift_round_i64((int64_t)c->ivf_gain * c->ivf_error, 24u));
}

q16_t tdesmc_step(struct tdesmc *c, const struct traj_point *ref, q16_t angle)
{
    struct estimate m;
    estimator_update(&c->est, angle, &m);
    q16_t e = sub_sat(ref->angle, m.angle);
    q16_t e_dot = sub_sat(ref->velocity, m.velocity);
    q16_t ke = mul_shift_sat(c->k, e, 16u);
    q16_t sech2;
    q16_t shape = tanh_sech2_q16(ke, &sech2);
    // Eq. (10): damping lambda1 k sech^2(k e) + lambda2 [1/s]. With sech^2 <= 1,
    // lambda1 k <= 2^30 and lambda2 <= 1000 the sum fits int32 unsaturated.
    q16_t damping = (q16_t)rshift_round_i64((int64_t)c->lambda1_k * sech2, 16u) + c->lambda2;
    q8_t v = tde_desired_accel(ref->accel, damping, e_dot, c->lambda1_lambda2, shape);
    // Reversal feed-forward: ff_gain * (theta_d-dot + lead * theta_d-ddot) within +-h,
    // the reference velocity lead seconds ahead to first order (with the filtered
    // acceleration), so that it turns before the reference reverses. lead <= 10 s
    // (Q16.16) times a Q24.8 acceleration is below 2^55; ff_gain < 2^24 and the
    // saturated velocity < 2^31 fit the Q.32 product. Without a lead (the paper's form)
    // none of it runs.
    q16_t velocity = ref->velocity;
    // One test for the two extensions that run per step (neither in the paper's form).
    if (c->extended) {
        if (c->ff_lead != 0) {
            c->lead_accel = lpf1_step(c->lead_accel, ref->accel, FF_LEAD_ALPHA);
            velocity = add_sat(velocity, sat_i32(rshift_round_i64(
                                             (int64_t)c->ff_lead * c->lead_accel, 8u)));
        }
        if (c->ivf_gain != 0)
            v = ivf_step(c, v, m.velocity, (uint8_t)((velocity ^ ref->velocity) < 0));
    }
    // The profile's current joins the reversal feed-forward: both stay out of the TDE
    // history, and the output limit applies to the sum. |ffwd| <= 4 A and |ff| <= 2 A:
    // the sum needs no saturation. Without h (the paper's form) the product is skipped.
    q16_t ff = c->ffwd;
    if (c->ff_current != 0)
        ff += clamp_i32(mul_shift_sat(c->ff_gain, velocity, 16u), -c->ff_current,
                        c->ff_current);
    // Hold-and-track: at a set point (theta_d-dot = 0) the output is kept once |e| is
    // within the band, until |e| leaves twice the band (a Schmitt trigger, so that
    // noise does not toggle it) or the reference moves. The held output includes the
    // profile's current as it was: at a set point the wire's angle, and with it its
    // temperature and heating power, is constant, so a profile from the model is flat
    // there (past the one knot interval that ramps into it, before |e| is in the band);
    // if a profile moves anyway, |e| leaves the band and the law takes over. Holding
    // it costs no instruction in the tick.
    uint32_t band = (uint32_t)c->hold_band << (c->holding ? 1u : 0u);
    c->holding = (uint8_t)((ref->velocity == 0) && (abs_u32(e) < band));
    // Reversal window: between the turn of the lead velocity and the reversal of the
    // reference the time-delay update is frozen and only the feed-forward acts, so that
    // the wire starts crossing the hysteresis gap early while the output is held by the
    // gap; the update would otherwise restore the current it takes away (lead 0: never).
    uint8_t reversing = (uint8_t)((velocity ^ ref->velocity) < 0);
    q16_t u = c->holding ? tde_hold(&c->tde, ff)
              : reversing ? tde_freeze(&c->tde, ff)
              : tde_step(&c->tde, v, m.accel, ff);

    // lambda1 <= 1000 and |tanh| < 1: the product needs no saturation.
    q16_t s = add_sat(e_dot, (q16_t)rshift_round_i64((int64_t)c->lambda1 * shape, 16u));
    signals_record(&c->sig, &m, e, e_dot, s, c->tde.eta_hat, u);
    return u;
}
