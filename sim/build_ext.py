"""Build smactl._native._smaplant, the cffi binding of the simulated rig (run by make).

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import sys

import cffi
from smactl.sim.native_build import CORE, CORE_CDEF, ROOT, compile_into_package

SIM = ROOT / "sim"

# The core's declarations come from native_build.py; these add the rig's. Structs the
# host fills are declared in full; "...;" lets the compiler place the rest.
SIM_CDEF = """
struct plant_params {
    double wire_diameter; double wire_rest_length; double wire_length_at_x0;
    double density; double specific_heat; double latent_heat;
    double resistance_martensite; double resistance_austenite;
    double convection; double ambient;
    double austenite_mid; double martensite_mid; double austenite_spread;
    double martensite_spread; double stress_slope; double reversal_band;
    double modulus_austenite; double modulus_martensite; double transformation_strain;
    double bias_preload; double bias_stiffness; double load;
    double mass; double damping; double coulomb_friction; double static_friction;
    double x_min; double x_max; double pulley_radius; double theta0;
    double substep; uint32_t substeps_per_tick;
    double expansion_austenite; double expansion_martensite;
    double rphase_fraction; double rphase_mid; double rphase_spread;
};
struct plant_state {
    double temperature; double xi; double x; double v; int32_t branch; ...;
};
struct plant { struct plant_state s; ...; };
int plant_init(struct plant *pl, const struct plant_params *params);
void plant_reset(struct plant *pl);
double plant_set_equilibrium(struct plant *pl, double theta_deg);
static const double PLANT_CURRENT_MAX;
int plant_set_load(struct plant *pl, double load);
int plant_tick(struct plant *pl, const double *current);
double plant_angle(const struct plant *pl);
double plant_wire_force(const struct plant *pl);
double plant_logistic(const struct plant *pl, double u);
int plant_run_hold(struct plant *pl, const double *current, size_t n,
                   double *theta, double *temperature, double *xi);

struct rig_params {
    int32_t dac_zero_code; int32_t dac_max_code; double dac_full_scale;
    double vi_gain; double vi_max; double vi_lag; uint32_t delay_ticks;
    double adc_lsb; int32_t adc_zero_code; int32_t adc_max_code;
    double noise_rms; uint64_t seed;
};
struct rig { double current; ...; };
int rig_init(struct rig *r, const struct rig_params *params, double substep, uint32_t substeps);
int rig_reset(struct rig *r, double current);
int32_t rig_dac_code(const struct rig *r, q16_t current);
double rig_dac_volts(const struct rig *r, int32_t code);
double rig_code_current(const struct rig *r, int32_t code);
double rig_drive(struct rig *r, int32_t code, double *current);
int32_t rig_sample(struct rig *r, double theta_deg);
q16_t rig_angle_q16(const struct rig *r, int32_t code);
double rig_normal(struct rig *r);
int rig_sample_batch(struct rig *r, const double *theta, size_t n, int32_t *code);

enum loop_law { LOOP_PID = 0, LOOP_TDESMC = 1, LOOP_LSMC = 2 };
static const uint32_t LOOP_NO_LOAD_CHANGE;
struct loop_config {
    enum loop_law law; struct pid_config pid; struct tdesmc_config tdesmc;
    struct lsmc_config lsmc; struct traj_seq traj; uint32_t ticks; uint32_t settle_ticks;
    uint32_t load_change_tick; double load_after; uint32_t preview_ticks;
    const int16_t *ffwd_knots; uint32_t ffwd_count; uint8_t ffwd_shift;
};
struct loop_trace {
    double *theta_ref; double *theta_true; double *theta_meas; double *current;
    double *temperature; double *xi; int32_t *u; int32_t *dac_code;
};
int loop_run(const struct loop_config *cfg, const struct plant_params *plant_params,
             const struct rig_params *rig_params, const struct loop_trace *out);

static const int FFWD_KNOT_FRAC_BITS; static const int FFWD_CAPACITY;
static const int FFWD_SHIFT_MIN; static const int FFWD_SHIFT_MAX; static const int FFWD_KNOT_MAX;
void ffwd_at_batch(const int16_t *knots, uint32_t count, unsigned shift, uint32_t first,
                   size_t n, int32_t *out);
"""

# Batch helpers so that long open-loop runs cross the FFI once per array.
SOURCE = """
#include <stddef.h>
#include "loop.h"
#include "lut.h"
int plant_run_hold(struct plant *pl, const double *current, size_t n,
                   double *theta, double *temperature, double *xi)
{
    double sub[PLANT_MAX_SUBSTEPS];
    for (size_t k = 0; k < n; k++) {
        for (uint32_t s = 0; s < pl->p.substeps_per_tick; s++)
            sub[s] = current[k];
        if (plant_tick(pl, sub) != 0)
            return -1;
        theta[k] = plant_angle(pl);
        temperature[k] = pl->s.temperature;
        xi[k] = pl->s.xi;
    }
    return 0;
}
void ffwd_at_batch(const int16_t *knots, uint32_t count, unsigned shift, uint32_t first,
                   size_t n, int32_t *out)
{
    for (size_t k = 0; k < n; k++)
        out[k] = ffwd_at(knots, count, shift, first + (uint32_t)k);
}
int rig_sample_batch(struct rig *r, const double *theta, size_t n, int32_t *code)
{
    for (size_t k = 0; k < n; k++)
        if ((code[k] = rig_sample(r, theta[k])) < 0)
            return -1;
    return 0;
}
"""


def main() -> None:
    build = ROOT / "build"
    libs = [build / "sim" / "libsmasim.a", build / "native" / "libsmacore.a"]
    for lib in libs:
        if not lib.exists():
            sys.exit(f"missing {lib}: run make")
    ffi = cffi.FFI()
    ffi.cdef(CORE_CDEF + SIM_CDEF)
    ffi.set_source(
        "smactl._native._smaplant",
        SOURCE,
        include_dirs=[str(SIM), str(CORE), str(ROOT / "firmware"), str(ROOT / "firmware" / "app")],
        extra_objects=[str(lib) for lib in libs],
        extra_compile_args=["-std=c11", "-O2"],
        # The firmware core is built under UBSan, so its runtime must be linked.
        extra_link_args=["-fsanitize=undefined"],
        libraries=["m"],
    )
    compile_into_package(ffi, "_smaplant", build / "sim" / "cffi")


if __name__ == "__main__":
    main()
