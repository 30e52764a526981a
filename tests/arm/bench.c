// Steady-state controllers whose single steps firmware/tools/size.py counts in Unicorn
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "law_configs.h" // TDESMC_PAPER, TDESMC_FILTERED, LSMC_FIG2, PID_PSO
#include "lut.h"         // tanh_q16, counted on its own by size.py
#include "traj.h"        // traj_seq_paper, traj_seq_eval

// size.py finds these by symbol name, calls bench_prepare and bench_next, counts
// each <law>_step(&bench_<law>, &bench_ref, bench_angle) it calls itself and asks
// bench_unsaturated whether the result is representative. The functions it calls
// are noinline so that the linker keeps a copy of each.
struct tdesmc bench_tdesmc;
struct tdesmc bench_tdesmc_paper;
struct lsmc bench_lsmc;
struct pid bench_pid;
struct traj_point bench_ref;
q16_t bench_angle;


void bench_prepare(void);
void bench_next(void);
int bench_unsaturated(q16_t u);

// 3 s into the first leg of the paper's mid-speed move (20 -> 40 deg in 10 s):
// velocity and acceleration are non-zero and nothing saturates.
enum { START_TICK = 3000, WARMUP_TICKS = 64, LAG = 1311, U_START = 32768 }; // 0.02 deg, 0.5 A
static struct traj_seq bench_seq;
static uint32_t bench_tick;

// Reference and measured angle of the next tick: a plant that lags by LAG.
__attribute__((noinline)) void bench_next(void)
{
    traj_seq_eval(&bench_seq, bench_tick++, &bench_ref);
    bench_angle = bench_ref.angle - LAG;
}

// An output strictly inside [0, u_max] took no clamp.
__attribute__((noinline)) int bench_unsaturated(q16_t u)
{
    return 0 < u && u < U_MAX_2A;
}

// Returns how many laws did not saturate.
static int step_all(void)
{
    return bench_unsaturated(tdesmc_step(&bench_tdesmc, &bench_ref, bench_angle))
           + bench_unsaturated(tdesmc_step(&bench_tdesmc_paper, &bench_ref, bench_angle))
           + bench_unsaturated(lsmc_step(&bench_lsmc, &bench_ref, bench_angle))
           + bench_unsaturated(pid_step(&bench_pid, &bench_ref, bench_angle));
}

// Initialise, start bumplessly at the reference under U_START and run until the
// delay lines and filters hold the moving trajectory.
__attribute__((noinline)) void bench_prepare(void)
{
    // tanh(0) = 0: this only keeps tanh_q16 linked for its own count.
    bench_angle = tanh_q16(0);
    traj_seq_paper(&bench_seq, TRAJ_MID);
    bench_tick = START_TICK;
    bench_next();
    tdesmc_init(&bench_tdesmc, &TDESMC_FILTERED);
    tdesmc_init(&bench_tdesmc_paper, &TDESMC_PAPER);
    lsmc_init(&bench_lsmc, &LSMC_FIG2);
    pid_init(&bench_pid, &PID_PSO);
    tdesmc_reset(&bench_tdesmc, bench_angle, U_START);
    tdesmc_reset(&bench_tdesmc_paper, bench_angle, U_START);
    lsmc_reset(&bench_lsmc, bench_angle, U_START);
    pid_reset(&bench_pid, bench_angle, U_START);
    for (unsigned i = 0; i < WARMUP_TICKS; i++) {
        step_all();
        bench_next();
    }
}

// Also runnable on its own under QEMU: exits 0 if one more step of each law stays
// clear of the limits.
int main(void)
{
    enum { LAW_COUNT = 4 };
    bench_prepare();
    return LAW_COUNT - step_all();
}
