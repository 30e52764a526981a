"""`smactl fit DIR --out FILE.toml`: plant-model parameters from a device characterization.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

Least squares (scipy) on the recorded trace: the C plant, started cold at rest, is driven
with the logged current and its angle compared with the logged raw angle. Only the
parameters in FITTED move; the sensor noise is measured at rest; everything else, and any
fitted parameter the data turn out not to pin down, stays at its prior (sim/params.toml).
docs/characterize.md explains the choices.
"""

from __future__ import annotations

import argparse
import copy
import json
import pathlib
import sys

import numpy as np

from smactl.sim import plantfile
from smactl.sim.plant import Plant, RigParams
from smactl.study import characterization

# name: (how the fit moves it, scale). "factor": value = prior * x; "offset": value =
# prior + x * scale. Convection sets the cooling time constant (given the priors of the
# wire's heat capacity), the two mid temperatures and spreads the loop's currents (given
# the resistance), bias stiffness the stress rise over the stroke (the loop's tilt), the
# pulley radius and theta0 the stroke in degrees and its rest angle.
FITTED = {"convection": ("factor", 1.0), "austenite_mid": ("offset", 10.0),
          "martensite_mid": ("offset", 10.0), "austenite_spread": ("factor", 1.0),
          "martensite_spread": ("factor", 1.0), "bias_stiffness": ("factor", 1.0),
          "pulley_radius": ("factor", 1.0), "theta0": ("offset", 1.0)}
BOUNDS = {"factor": (0.2, 5.0), "offset": (-5.0, 5.0)}
# A fitted parameter is identified when its standard error is below this share of its
# value (offsets: of one scale step); otherwise it goes back to its prior.
IDENTIFIED_SE = 0.02
REFIT_ROUNDS = 1
BLOCK_TICKS = 20  # residuals of 20-tick means: all samples, 50 Hz against seconds-long dynamics
NOT_FITTED = ("not fitted: the current-to-angle record does not separate it from the "
              "fitted parameters")
# The segments the fit does not see and then predicts: the second step and its decay
# (characterize's last 39 s), a response from cold that the loops and the first step
# only imply. Its residual says how well the model explains the actuator.
HELD_OUT = ("step_2_on", "step_2_hold", "step_2_off")


class FitError(RuntimeError):
    """A fit that cannot run (one line, exit code 1)."""


def _apply(prior: RigParams, x: np.ndarray, names: list[str]) -> RigParams:
    p = copy.deepcopy(prior)
    for name, v in zip(names, x, strict=True):
        kind, scale = FITTED[name]
        p.plant[name] = prior.plant[name] * v if kind == "factor" else \
            prior.plant[name] + v * scale
    return p


def simulate(params: RigParams, u: np.ndarray) -> np.ndarray:
    """The plant's angle [deg] per tick for the logged current u [A], from cold rest.

    The current reaches the wire delay_ticks + 1 ticks after the firmware wrote it (the
    external-plant convention plus the converter's delay); its 2 ms lag is negligible.
    """
    shift = int(params.rig["delay_ticks"]) + 1
    current = np.concatenate([np.zeros(shift), u[:-shift]])
    plant = Plant(params)
    plant.reset()
    return plant.run(current)["theta"]


LAG_GRID_S = np.arange(0.0, 0.0101, 0.00025)  # candidate lags for each step
LAG_BEFORE, LAG_AFTER = 60, 60  # ticks around a step's rise compared
MIN_LAG_STEPS = 3


def converter_lag(params: RigParams, u: np.ndarray, theta: np.ndarray, segments) -> dict | None:
    """The delay [s] from the device's current write to the wire's current (the
    sampling convention's tick, the converter's transport delay and its pole, as one),
    from the lag steps: per step, the delay at which params' plant, run from cold on the
    logged current up to just before the step, best follows the raw angle over the
    LAG_AFTER ticks after the rise (the pre-step mean removed). The plant's own onset
    (stiction, the slider's mass) thus counts as the plant's, not as lag. Mean and its
    standard error over the steps; None without them (an older record)."""
    from smactl._native._smaplant import ffi, lib

    rises = []
    for name, a, b in segments:
        if name.startswith("lag_step_") and a > LAG_BEFORE and b + LAG_AFTER < len(u):
            before = float(u[a - 1])
            k = a + int(np.argmax(u[a:b] > before + 0.5 * (float(np.max(u[a:b])) - before)))
            rises.append(k)
    if len(rises) < MIN_LAG_STEPS:
        return None
    shift = int(params.rig["delay_ticks"]) + 1
    plant = Plant(params)
    plant.reset()
    size, sub = ffi.sizeof("struct plant"), plant.substeps
    current, done, states = np.concatenate([np.zeros(shift), u[:-shift]]), 0, []
    for k in rises:
        plant.run(current[done:k - LAG_BEFORE])
        done = k - LAG_BEFORE
        state = ffi.new("struct plant *")
        ffi.memmove(state, plant.state, size)
        states.append(state)
    work, cur = ffi.new("struct plant *"), ffi.new("double[]", sub)
    per_step = []
    for k, state in zip(rises, states, strict=True):
        window = np.arange(k - LAG_BEFORE, k + LAG_AFTER)
        costs = []
        for lag in LAG_GRID_S:
            ffi.memmove(work, state, size)
            sim = np.empty(len(window))
            for j, tick in enumerate(window):
                for s in range(sub):  # the current written lag earlier, per sub-step
                    cur[s] = u[int(np.floor(tick + (s + 0.5) / sub - lag * 1000.0))]
                if lib.plant_tick(work, cur) != 0:
                    raise FitError(f"tick {tick}: a logged current the plant refuses")
                sim[j] = lib.plant_angle(work)
            r = theta[window] - sim
            r -= np.mean(r[:LAG_BEFORE - 5])
            costs.append(float(np.sum(r[LAG_BEFORE:] ** 2)))
        per_step.append(float(LAG_GRID_S[int(np.argmin(costs))]))
    lags = np.asarray(per_step)
    return {"value_s": float(lags.mean()),
            "standard_error_s": float(lags.std(ddof=1) / np.sqrt(len(lags))),
            "per_step_s": per_step}


def noise_from_rest(noise_deg_rms: float, params: RigParams) -> float:
    """raw_noise_counts that gives the raw noise measured at rest: the measured variance is
    the noise's plus lsb^2 / 12 of (noise-dithered) quantisation."""
    lsb = params.rig["adc_lsb"]
    return float(np.sqrt(max(noise_deg_rms**2 - lsb**2 / 12.0, 0.0)) / lsb)


def _blocks(x: np.ndarray) -> np.ndarray:
    n = len(x) // BLOCK_TICKS * BLOCK_TICKS
    return x[:n].reshape(-1, BLOCK_TICKS).mean(axis=1)


def measured_start(prior: RigParams, summary: dict) -> dict[str, float]:
    """Starting coordinates from what characterize measured, not the prior: convection
    from the cooling time constant (rho c d / (4 tau)), the mid temperatures from its
    first-order estimate of the heating and cooling mid-stroke temperatures. From the
    prior a wire of another size may not move at all at its own currents (the thin
    foreign wire transforms at 0.6-0.9 A, the prior at 1.0-1.5 A): the residuals are
    then flat and nothing is identified."""
    pl, start = prior.plant, {}
    tau = summary.get("cooling_time_constant_s")
    if tau:
        h = pl["density"] * pl["specific_heat"] * pl["wire_diameter"] / (4.0 * tau)
        start["convection"] = h / pl["convection"]
    for name, key in (("austenite_mid", "heating_mid_c"), ("martensite_mid", "cooling_mid_c")):
        if summary.get(key) is not None:
            start[name] = (summary[key] - pl[name]) / FITTED[name][1]
    return {n: float(np.clip(v, *BOUNDS[FITTED[n][0]])) for n, v in start.items()}


def _least_squares(prior: RigParams, u, theta, names: list[str], seen: np.ndarray,
                   start: dict[str, float] | None = None):
    """Fit names on the ticks where seen is true (the plant still runs the whole record),
    from start's coordinates where it has them (else the prior)."""
    from scipy.optimize import least_squares

    used = _blocks(seen.astype(float)) == 1.0  # blocks wholly in the fitted part
    measured = _blocks(theta)[used]

    def residuals(x):
        try:
            return _blocks(simulate(_apply(prior, x, names), u))[used] - measured
        except ValueError:  # parameters the plant refuses: a large, smooth penalty
            return np.full(measured.size, 1e3)

    start = start or {}
    x0 = np.array([start.get(n, 1.0 if FITTED[n][0] == "factor" else 0.0) for n in names])
    lo = [BOUNDS[FITTED[n][0]][0] for n in names]
    hi = [BOUNDS[FITTED[n][0]][1] for n in names]
    result = least_squares(residuals, x0, bounds=(lo, hi), diff_step=1e-3, x_scale=1.0,
                           xtol=1e-6, ftol=1e-8, max_nfev=60 * len(names))
    dof = max(measured.size - len(names), 1)
    variance = 2.0 * result.cost / dof
    return result.x, standard_errors(result.jac, variance), float(np.sqrt(variance))


def standard_errors(jac: np.ndarray, variance: float) -> np.ndarray:
    """Per column of jac, sqrt(diag((J^T J)^-1) variance); inf for a column that moves
    nothing, or the weakest of a set that moves the residuals only together."""
    norms = np.linalg.norm(jac, axis=0)
    live = [k for k in range(jac.shape[1]) if norms[k] > 1e-9 * max(norms.max(), 1e-300)]
    se = np.full(jac.shape[1], np.inf)
    while live:
        j = jac[:, live]
        if np.linalg.cond(j) < 1e6:  # J^T J then inverts to about 1e-4
            cov = np.linalg.inv(j.T @ j) * variance
            se[live] = np.sqrt(np.clip(np.diag(cov), 0.0, None))
            break
        live.remove(min(live, key=lambda k: norms[k]))
    return se


def fit(directory: str | pathlib.Path, prior: RigParams | None = None,
        held_out: tuple[str, ...] = HELD_OUT) -> tuple[RigParams, dict]:
    """The fitted parameters and a report (values, standard errors, residuals)."""
    summary, u, theta = characterization.load_characterization(directory)
    return fit_record(summary, u, theta, prior, directory, held_out)


def rest_angle_prior(prior: RigParams, x, names: list[str], u, summary: dict) -> RigParams:
    """prior with theta0 moved so that the plant of the fit (x on names, theta0 at the
    prior) rests at the rest angle characterize measured, not at the prior's (10 deg
    where a record says 8.0). The angle is theta0 plus the travel: the shift is
    additive. Unchanged without a rest segment or angle in the summary."""
    rest = [(a, b) for n, a, b in summary["segments"] if n == "rest"]
    if not rest or summary.get("rest_angle_deg") is None:
        return prior
    a, b = rest[0]
    keep = [k for k, n in enumerate(names) if n != "theta0"]
    model = simulate(_apply(prior, np.asarray(x)[keep], [names[k] for k in keep]), u[:b])
    out = copy.deepcopy(prior)
    out.plant["theta0"] = prior.plant["theta0"] + summary["rest_angle_deg"] - float(
        np.mean(model[a:b]))
    return out


def held_out_mask(segments, n: int, held_out: tuple[str, ...]) -> np.ndarray:
    """True on the ticks of the held-out segments (those of the record that has them)."""
    mask = np.zeros(n, bool)
    for name, a, b in segments:
        if name in held_out:
            mask[a:b] = True
    return mask


def fit_record(summary: dict, u: np.ndarray, theta: np.ndarray, prior: RigParams | None,
               directory: str | pathlib.Path,
               held_out: tuple[str, ...] = HELD_OUT) -> tuple[RigParams, dict]:
    """fit() on a record in memory: summary (segments as (name, start, end)), the
    per-tick current and raw angle; directory names it in errors and the report. The
    held_out segments are not fitted; the report gives their residual."""
    prior = prior or RigParams.from_file()
    names = list(FITTED)
    rejected: dict[str, str] = {}
    hidden = held_out_mask(summary["segments"], len(u), held_out)
    start = measured_start(prior, summary)
    if hidden.all():
        raise FitError(f"{directory}: the held-out segments are the whole record")
    # Refit once without the parameters the data do not pin down, from the first fit's
    # values, and keep what that fit gives (x always matches names). From the measured
    # start again, or with more rounds, a poor fit cascades: each refit with fewer
    # parameters has larger residuals, so larger standard errors, and rejects more (on
    # the thin foreign wire down to nothing, or to convection alone, 40 % of the stroke).
    for round_ in range(REFIT_ROUNDS + 1):
        x, se, rms = _least_squares(prior, u, theta, names, ~hidden, start)
        weak = []
        for name, v, s in zip(names, x, se, strict=True):
            kind = FITTED[name][0]
            share = s / abs(v) if kind == "factor" else s
            if round_ < REFIT_ROUNDS and (not np.isfinite(share) or share > IDENTIFIED_SE):
                weak.append(name)
                rejected[name] = (f"not identifiable from this record (standard error "
                                  f"{share:.1%} of its value); left at its prior")
        if not weak:
            break
        if "theta0" in weak:
            prior = rest_angle_prior(prior, x, names, u, summary)
            rejected["theta0"] = rejected["theta0"].replace(
                "left at its prior", "set from the rest angle characterize measured")
        start = {**start, **{n: float(v) for n, v in zip(names, x, strict=True) if n not in weak}}
        for n in weak:
            start.pop(n, None)
        names = [n for n in names if n not in weak]
        if not names:
            raise FitError(f"{directory}: the record identifies none of {', '.join(FITTED)}")
    fitted = _apply(prior, x, names)
    fitted.sensor["raw_noise_counts"] = noise_from_rest(summary["noise_deg_rms"], prior)
    model = simulate(fitted, u)
    report = {"directory": str(directory), "residual_rms_deg": float(np.sqrt(np.mean(
        (model - theta) ** 2))), "residual_rms_block_mean_deg": rms,
        "noise_deg_rms": summary["noise_deg_rms"], "parameters": {}, "left_at_prior": {}}
    for name, s in zip(names, se, strict=True):
        kind, scale = FITTED[name]
        err = prior.plant[name] * s if kind == "factor" else s * scale
        report["parameters"][name] = {"value": fitted.plant[name], "prior": prior.plant[name],
                                      "standard_error": float(err)}
    report["parameters"]["raw_noise_counts"] = {
        "value": fitted.sensor["raw_noise_counts"],
        "prior": prior.sensor["raw_noise_counts"], "standard_error": None,
        "how": "from the rest record's raw noise"}
    report["converter_lag"] = converter_lag(fitted, u, theta, summary["segments"])
    report["hysteresis_width_k"] = fitted.plant["austenite_mid"] - fitted.plant["martensite_mid"]
    report["left_at_prior"] = dict(rejected)
    for section in ("plant", "rig"):
        for name in getattr(prior, section):
            if name not in FITTED and name not in rejected:
                report["left_at_prior"][name] = NOT_FITTED
    report["segments_residual_rms_deg"] = {
        n: float(np.sqrt(np.mean((model[a:b] - theta[a:b]) ** 2)))
        for n, a, b in summary["segments"] if b > a}
    report["held_out"] = held_out_report(model, theta, hidden, summary, held_out)
    return fitted, report | {"_model": model, "_u": u, "_theta": theta}


# Above this share of the stroke on the held-out segment, the model does not explain the
# actuator: 1 % of a 40 deg stroke is 0.4 deg, ten times the hold band, four times the
# shipped default's low-speed RMS on the own rig, so a tuning on such a fit optimises
# errors the plant does not have.
EXPLAINS_PERCENT = 1.0


def held_out_report(model, theta, hidden: np.ndarray, summary: dict,
                    held_out: tuple[str, ...]) -> dict:
    """Residual RMS [deg, % of the stroke] on the fitted and on the held-out ticks."""
    stroke = summary.get("stroke_deg")

    def rms(mask):
        return float(np.sqrt(np.mean((model[mask] - theta[mask]) ** 2))) if mask.any() \
            else None

    out = {"segments": [n for n in held_out if any(s[0] == n for s in summary["segments"])],
           "residual_rms_deg": rms(hidden), "fitted_residual_rms_deg": rms(~hidden),
           "stroke_deg": stroke, "explains_threshold_percent": EXPLAINS_PERCENT}
    for key in ("residual_rms_deg", "fitted_residual_rms_deg"):
        value = out[key]
        out[key.replace("_deg", "_percent_of_stroke")] = (
            100.0 * value / stroke if value is not None and stroke else None)
    share = out["residual_rms_percent_of_stroke"]
    out["model_explains_actuator"] = None if share is None else bool(share <= EXPLAINS_PERCENT)
    return out


def plot(path: pathlib.Path, report: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    model, u, theta = report["_model"], report["_u"], report["_theta"]
    t = np.arange(len(u)) / 1000.0
    fig, (ax_t, ax_i) = plt.subplots(1, 2, figsize=(13, 4.5))
    ax_t.plot(t, characterization.smooth(theta), label="measured (0.1 s mean)")
    ax_t.plot(t, model, "--", label="fitted plant")
    ax_t.set(xlabel="time [s]", ylabel="angle [deg]",
             title=f"residual RMS {report['residual_rms_deg']:.3f} deg")
    ax_i.plot(u, characterization.smooth(theta), label="measured")
    ax_i.plot(u, model, "--", label="fitted plant")
    ax_i.set(xlabel="current [A]", ylabel="angle [deg]", title="angle vs current")
    for ax in (ax_t, ax_i):
        ax.grid(True)
        ax.legend(loc="upper left")  # "best" searches every point: slow on a long log
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(args: argparse.Namespace) -> int:
    out = pathlib.Path(args.out)
    if out.suffix != ".toml":
        raise FitError(f"{out}: the plant file must end in .toml")
    fitted, report = fit(args.dir)
    sources = {name: f"fitted by smactl fit from {args.dir} (standard error "
                     f"{r['standard_error']:.3g})" for name, r in report["parameters"].items()
               if r["standard_error"] is not None}
    sources["raw_noise_counts"] = f"measured at rest by smactl characterize ({args.dir})"
    sources.update({n: f"prior: {why}" for n, why in report["left_at_prior"].items()
                    if n in FITTED})
    plantfile.write(out, fitted, sources, [
        f"Plant fitted by `smactl fit {args.dir}` to a device characterization",
        (f"residual RMS {report['residual_rms_deg']:.4f} deg over the whole record "
        f"(sensor noise at rest {report['noise_deg_rms']:.4f} deg)"),
        "SPDX-License-Identifier: MIT"])
    figure = out.with_suffix(".png")
    plot(figure, report)
    public = {k: v for k, v in report.items() if not k.startswith("_")}
    out.with_suffix(".fit.json").write_text(json.dumps(public, indent=2) + "\n")
    print(f"{'parameter':22}{'fitted':>14}{'prior':>14}{'std err':>12}")
    for name, r in report["parameters"].items():
        se = "" if r["standard_error"] is None else f"{r['standard_error']:12.3g}"
        print(f"{name:22}{r['value']:14.6g}{r['prior']:14.6g}{se}")
    for name, why in report["left_at_prior"].items():
        if name in FITTED:
            print(f"{name:22} {why}")
    print(f"hysteresis width {report['hysteresis_width_k']:.2f} K (austenite_mid - "
          "martensite_mid)")
    lag = report["converter_lag"]
    print("converter lag "
          + (f"{lag['value_s'] * 1000:.2f} +- {lag['standard_error_s'] * 1000:.2f} ms "
          "(write to wire current; delay_ticks and vi_lag stay at their priors)"
          if lag else "not measured (no lag steps in the record)"))
    held = report["held_out"]
    if held["residual_rms_deg"] is not None:
        print(f"held-out residual RMS {held['residual_rms_deg']:.4f} deg = "
              f"{held['residual_rms_percent_of_stroke']:.2f} % of the stroke on "
              f"{', '.join(held['segments'])} (fitted part {held['fitted_residual_rms_deg']:.4f}"
              f" deg = {held['fitted_residual_rms_percent_of_stroke']:.2f} %)")
        if not held["model_explains_actuator"]:
            print(f"the model does not explain this actuator (held-out residual above "
                  f"{EXPLAINS_PERCENT:g} % of the stroke): a tuning on this fit optimises a "
                  "plant that is not the device; verify on the device", file=sys.stderr)
    print(f"residual RMS {report['residual_rms_deg']:.4f} deg; wrote {out}, {figure} and "
          f"{out.with_suffix('.fit.json')}", file=sys.stderr)
    return 0
