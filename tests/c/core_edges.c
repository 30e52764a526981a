// Edge inputs for every law under ASan/UBSan: rails, INT32_MIN, saturation, limits
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include <stdio.h>  // fprintf for failures
#include "lsmc.h"   // lsmc_*
#include "pid.h"    // pid_*
#include "tdesmc.h" // tdesmc_*

static int failures;

static void check(int ok, const char *what)
{
    if (!ok) {
        fprintf(stderr, "FAIL %s\n", what);
        failures++;
    }
}

static const int32_t EXTREMES[] = { INT32_MIN, INT32_MIN + 1, -1, 0, 1, INT32_MAX - 1, INT32_MAX };
enum { N_EXTREMES = sizeof(EXTREMES) / sizeof(EXTREMES[0]) };

static const q16_t U_MAX = 2 * 65536;

int main(void)
{
    struct estimator_config est = { .prefilter_order = 2, .prefilter_alpha = 250000000, .delay = 15 };
    struct tde_config tde = { .mbar = INT32_MAX, .eta_alpha = 100000000,
                              .limit = { .u_max = U_MAX, .slew_max = 0 } };
    struct tdesmc_config tc = { .est = est, .tde = tde, .lambda1 = INT32_MAX,
                                .lambda2 = INT32_MAX, .k = INT32_MAX };
    struct lsmc_config lc = { .est = est, .tde = tde, .lambda1 = INT32_MAX, .lambda2 = INT32_MAX };
    struct pid_config pc = { .est = est, .kp = INT32_MAX, .ki = INT32_MAX, .kd = INT32_MAX,
                             .deriv_alpha = INT32_MAX, .limit = { .u_max = U_MAX, .slew_max = 655 } };
    struct tdesmc t;
    struct lsmc l;
    struct pid p;
    tdesmc_init(&t, &tc);
    lsmc_init(&l, &lc);
    pid_init(&p, &pc);
    for (unsigned a = 0; a < N_EXTREMES; a++) {
        for (unsigned b = 0; b < N_EXTREMES; b++) {
            struct traj_point ref = { EXTREMES[a], EXTREMES[b], EXTREMES[(a + b) % N_EXTREMES] };
            for (unsigned c = 0; c < N_EXTREMES; c++) {
                q16_t ut = tdesmc_step(&t, &ref, EXTREMES[c]);
                q16_t ul = lsmc_step(&l, &ref, EXTREMES[c]);
                q16_t u_prev = p.u_prev;
                q16_t up = pid_step(&p, &ref, EXTREMES[c]);
                check(ut >= 0 && ut <= U_MAX, "tdesmc output within [0, u_max]");
                check(ul >= 0 && ul <= U_MAX, "lsmc output within [0, u_max]");
                check(up >= 0 && up <= U_MAX, "pid output within [0, u_max]");
                check(up - u_prev <= 655 && u_prev - up <= 655, "pid slew limit");
            }
        }
    }
    // Far beyond a realistic error the tanh surface saturates at lambda1.
    struct tdesmc_config sc = tc;
    sc.lambda1 = 8 * 65536;
    sc.lambda2 = 8 * 65536;
    sc.k = 65536;
    tdesmc_init(&t, &sc);
    tdesmc_reset(&t, 0, 65536);
    struct traj_point far = { 100 * 65536, 0, 0 };
    tdesmc_step(&t, &far, 0);
    // tanh saturates within its 1e-4 bound: s lies within 8e-4 deg/s of lambda1.
    check(t.sig.surface >= 8 * 65536 - 53 && t.sig.surface <= 8 * 65536, "surface bounded by lambda1");
    if (failures == 0)
        printf("core edges: all checks passed\n");
    return failures != 0;
}
