"""Build smactl._native._smacore, the cffi binding of the firmware core (run by make firmware).

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import pathlib
import sys

import cffi

ROOT = pathlib.Path(__file__).resolve().parents[3]
CORE = ROOT / "firmware" / "core"
OUT = ROOT / "host" / "smactl" / "_native"

# The core's API as the host sees it, shared with sim/build_ext.py. Fields the host sets
# or reads are declared; "...;" lets the compiler fill in the rest.
CORE_CDEF = """
typedef int32_t q16_t; typedef int32_t q24_t; typedef int32_t q8_t;
typedef int32_t q31_t;

q16_t tanh_q16(q16_t x);
q16_t sech2_q16(q16_t x);

struct traj_point { q16_t angle; q16_t velocity; q8_t accel; };
struct traj_move { q16_t from; q16_t delta; uint32_t ticks; ...; };
struct traj_seq { struct traj_move moves[8]; uint8_t count; };
void traj_move_quintic(struct traj_move *m, q16_t from, q16_t to, uint32_t ticks);
void traj_move_hold(struct traj_move *m, q16_t at, uint32_t ticks);
void traj_move_step(struct traj_move *m, q16_t to);
void traj_eval(const struct traj_move *m, uint32_t tick, struct traj_point *out);
void traj_seq_paper(struct traj_seq *seq, int speed);
uint32_t traj_seq_ticks(const struct traj_seq *seq);
void traj_seq_eval(const struct traj_seq *seq, uint32_t tick, struct traj_point *out);
void traj_seq_preview(const struct traj_seq *seq, uint32_t tick, uint32_t ahead,
                      struct traj_point *ref);

struct estimator_config { uint8_t prefilter_order; q31_t prefilter_alpha; uint8_t delay; };
struct output_limit { q16_t u_max; q16_t slew_max; };
struct tde_config { q31_t mbar; q31_t eta_alpha; struct output_limit limit; };
struct ctrl_signals {
    q16_t angle_filtered; q16_t error; q16_t error_rate; q16_t surface;
    q8_t accel_delayed; q16_t eta_hat; q16_t u;
};

struct tdesmc_config {
    struct estimator_config est; struct tde_config tde; q16_t lambda1; q16_t lambda2; q16_t k;
    q16_t hold_band; q16_t ff_current; q16_t ff_velocity; q16_t ff_lead; q16_t ivf_gain;
};
struct tdesmc { struct ctrl_signals sig; q16_t ffwd; ...; };
void tdesmc_init(struct tdesmc *c, const struct tdesmc_config *cfg);
void tdesmc_reset(struct tdesmc *c, q16_t angle, q16_t u);
q16_t tdesmc_step(struct tdesmc *c, const struct traj_point *ref, q16_t angle);

struct lsmc_config {
    struct estimator_config est; struct tde_config tde; q16_t lambda1; q16_t lambda2;
};
struct lsmc { struct ctrl_signals sig; q16_t ffwd; ...; };
void lsmc_init(struct lsmc *c, const struct lsmc_config *cfg);
void lsmc_reset(struct lsmc *c, q16_t angle, q16_t u);
q16_t lsmc_step(struct lsmc *c, const struct traj_point *ref, q16_t angle);

struct pid_config {
    struct estimator_config est; q16_t kp; q16_t ki; q16_t kd; q31_t deriv_alpha;
    struct output_limit limit;
};
struct pid { struct ctrl_signals sig; q16_t ffwd; ...; };
void pid_init(struct pid *c, const struct pid_config *cfg);
void pid_reset(struct pid *c, q16_t angle, q16_t u);
q16_t pid_step(struct pid *c, const struct traj_point *ref, q16_t angle);
"""

BATCH_CDEF = """
void tanh_q16_batch(const int32_t *x, int32_t *y, size_t n);
void sech2_q16_batch(const int32_t *x, int32_t *y, size_t n);
"""

# Batch helpers so that exhaustive table tests cross the FFI once per array.
SOURCE = """
#include <stddef.h>
#include "lut.h"
#include "traj.h"
#include "tdesmc.h"
#include "lsmc.h"
#include "pid.h"
void tanh_q16_batch(const int32_t *x, int32_t *y, size_t n)
{ for (size_t i = 0; i < n; i++) y[i] = tanh_q16(x[i]); }
void sech2_q16_batch(const int32_t *x, int32_t *y, size_t n)
{ for (size_t i = 0; i < n; i++) y[i] = sech2_q16(x[i]); }
"""


def compile_into_package(ffi: cffi.FFI, module: str, tmpdir: pathlib.Path) -> None:
    """Compile ffi's module smactl._native.<module> and copy it into host/smactl/_native."""
    OUT.mkdir(exist_ok=True)
    init = OUT / "__init__.py"
    if not init.exists():
        init.write_text('"""Compiled extensions, built by make; do not edit."""\n')
    ffi.compile(tmpdir=str(tmpdir), verbose=False)
    for path in sorted((tmpdir / "smactl" / "_native").glob(f"{module}*")):
        (OUT / path.name).write_bytes(path.read_bytes())


def main() -> None:
    lib = ROOT / "build" / "native" / "libsmacore.a"
    if not lib.exists():
        sys.exit(f"missing {lib}: run make firmware")
    ffi = cffi.FFI()
    ffi.cdef(CORE_CDEF + BATCH_CDEF)
    ffi.set_source(
        "smactl._native._smacore",
        SOURCE,
        include_dirs=[str(CORE)],
        extra_objects=[str(lib)],
        extra_compile_args=["-std=c11", "-O2", "-fsanitize=undefined"],
        extra_link_args=["-fsanitize=undefined"],
    )
    compile_into_package(ffi, "_smacore", ROOT / "build" / "native" / "cffi")


if __name__ == "__main__":
    main()
