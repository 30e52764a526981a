"""`smactl autotune`: its inputs, the uncertainty set, the choice of what to apply, the
fit's held-out segment and measured start, and the whole workflow on a foreign plant.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import json
import re
import shutil

import numpy as np
import pytest
from smactl import cli
from smactl.device import api
from smactl.sim import closed_loop, plantfile
from smactl.sim.foreign import ForeignPlant
from smactl.sim.plant import PARAMS_FILE, RigParams
from smactl.study import autotune, characterization, devtune, fit, tune


def run_cli(capsys, *argv) -> tuple[int, str]:
    try:
        code = cli.main(list(argv))
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    return code, capsys.readouterr().err


def one_line(err: str, pattern: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err and re.search(pattern, lines[0]), err


@pytest.mark.parametrize("args, pattern", [
    (["--margin", "0.9"], r"--margin: '0.9': want a share in \[0, 0.5\]"),
    (["--margin", "nan"], r"--margin"),
    (["--pid-particles", "0"], r"--pid-particles: '0': want a whole number >= 1"),
    (["--tde-iterations", "1_0"], r"--tde-iterations: '1_0'"),
    (["--max-compute-s", "1e9"], r"--max-compute-s: '1e9': want seconds in \[1, 3600\]"),
    (["--max-current", "-1"], r"--max-current"),
    (["--set", "i2t_continuous"], r"--set: 'i2t_continuous': want KEY=VALUE"),
    (["--seed", "-1"], r"--seed"),
])
def test_bad_options_are_usage_errors_before_any_device(capsys, tmp_path, args, pattern):
    """Mutation caught: an option parsed with float()/int() (1_0 and nan accepted) or
    without its range; the device path does not exist, so reaching it would exit 3."""
    code, err = run_cli(capsys, "-d", str(tmp_path / "none"), "autotune", "--out",
                        str(tmp_path / "o"), *args)
    assert code == 2
    one_line(err, pattern)


def test_a_foreign_out_directory_is_refused_before_the_device(capsys, tmp_path):
    """Mutation caught: dropping check_out (the missing device would exit 3 instead), or
    letting a non-empty directory that is no autotune's be written into."""
    out = tmp_path / "o"
    out.mkdir()
    (out / "mine.txt").write_text("keep me")
    code, err = run_cli(capsys, "-d", str(tmp_path / "none"), "autotune", "--out", str(out))
    assert code == 2 and (out / "mine.txt").read_text() == "keep me"
    one_line(err, r"not empty and not an autotune's \(--force")


def test_an_unknown_device_parameter_is_refused_before_anything_moves(capsys, tmp_path):
    """Mutation caught: --set written after characterize starts, or unchecked."""
    code, err = run_cli(capsys, "-d", "sim", "autotune", "--out", str(tmp_path / "o"),
                        "--set", "turbo=1")
    assert code == 7
    one_line(err, r"turbo")
    assert not (tmp_path / "o" / autotune.CHAR_DIR).exists()


def test_the_uncertainty_set_moves_thermal_and_hysteresis_by_the_margin():
    """Mutation caught: a sign or scale slip in uncertainty_set (a plant not 10 % away),
    moving the hysteresis' centre instead of its width, or one noise seed for all."""
    fitted = RigParams.from_file()
    pl = fitted.plant
    plants = autotune.uncertainty_set(fitted, 0.1)
    assert len(plants) == 5 and len({seed for _n, _p, seed in plants}) == 5
    conv = sorted(p.plant["convection"] / pl["convection"] for _n, p, _s in plants)
    assert conv == pytest.approx([0.9, 1.0, 1.0, 1.0, 1.1])
    width = pl["austenite_mid"] - pl["martensite_mid"]
    centre = pl["austenite_mid"] + pl["martensite_mid"]
    widths = sorted((p.plant["austenite_mid"] - p.plant["martensite_mid"]) / width
                    for _n, p, _s in plants)
    assert widths == pytest.approx([0.9, 1.0, 1.0, 1.0, 1.1])
    assert all(p.plant["austenite_mid"] + p.plant["martensite_mid"] == pytest.approx(centre)
               for _n, p, _s in plants)
    spreads = sorted(p.plant["austenite_spread"] / pl["austenite_spread"] for _n, p, _s in plants)
    assert spreads == pytest.approx([0.9, 1.0, 1.0, 1.0, 1.1])


def test_a_pid_on_its_box_edge_is_named():
    """Mutation caught: a box-edge check that misses the upper edge (the foreign fits'
    kp 10) or flags an interior point."""
    assert autotune.pid_box_edges({"kp": 10.0, "ki": 0.9, "kd": 0.87}) == ["kp"]
    assert autotune.pid_box_edges({"kp": 5.0, "ki": 0.0, "kd": 0.5}) == ["ki"]
    assert autotune.pid_box_edges({"kp": 5.0, "ki": 1.0, "kd": 0.5}) == []


def _measured(rms, holds=(0.0, 0.0, 0.0), fault=None):
    return {"speeds": {s: {"rms_deg": r, "fault": fault} for s, r in zip(autotune.SPEEDS, rms, strict=True)},
            "holds": {f"{a:g}": {"pp_deg": h} for a, h in zip((20, 30, 40), holds, strict=True)}}


def test_only_a_candidate_the_device_measured_better_is_chosen():
    """Mutation caught: choosing by the prediction or by the mean alone (b is better on
    the mean but 6 % worse at high), ignoring holds (c hunts) or the box edge (d)."""
    measured = {"current": _measured((0.10, 0.20, 1.00), (0.0, 0.02, 0.0)),
                "a": _measured((0.08, 0.15, 1.04)),
                "b": _measured((0.05, 0.10, 1.06)),
                "c": _measured((0.05, 0.10, 0.50), (0.0, 0.3, 0.0)),
                "d": _measured((0.01, 0.01, 0.10))}
    chosen, _why = autotune.choose(measured, {"d": "PSO ended on its box edge (kp)"})
    assert chosen == "a"
    chosen, why = autotune.choose({"current": measured["current"], "b": measured["b"],
                                   "c": measured["c"]}, {})
    assert chosen is None and "b: worse at high" in why and "c: holds 0.300" in why


def test_the_fit_stage_is_resumed_from_its_files(tmp_path):
    """Mutation caught: a resume that fits again (there is no characterization here, so
    fitting would fail) or ignores the stored plant."""
    shutil.copy(PARAMS_FILE, tmp_path / autotune.PLANT_FILE)
    (tmp_path / "plant.fit.json").write_text(json.dumps({"held_out": {}}))
    fitted, report = autotune.stage_fit(tmp_path, {})
    assert report == {"held_out": {}}
    assert fitted.plant == plantfile.load(PARAMS_FILE).plant


def _ramp_record(params: RigParams):
    """A 90 s heat-and-cool record of params' plant: (summary, u, theta)."""
    prog = characterization.Programme()
    prog.hold("rest", 0.0, 5.0)
    prog.ramp("major_loop", [1.6, 0.0], 0.08)
    prog.hold("step_2_on", 1.6, 8.0)
    prog.hold("step_2_off", 0.0, 12.0)
    u = prog.currents()
    theta = fit.simulate(params, u)
    summary = {"segments": prog.segments, "stroke_deg": float(np.ptp(theta))}
    return summary, u, theta


def test_the_held_out_segment_is_not_fitted_but_reported():
    """Mutation caught: least squares over every block (the held-out segment's 20 deg
    offset then drags convection far from the truth), or a held-out residual taken over
    the fitted ticks (then near zero, not the offset)."""
    prior = RigParams.from_file()
    truth = RigParams.from_file()
    truth.plant["convection"] *= 1.2
    summary, u, theta = _ramp_record(truth)
    hidden = fit.held_out_mask(summary["segments"], len(u), fit.HELD_OUT)
    theta = theta + np.where(hidden, 20.0, 0.0)  # what the model cannot know
    x, _se, _rms = fit._least_squares(prior, u, theta, ["convection"], ~hidden)
    assert x[0] == pytest.approx(1.2, rel=0.01)
    model = fit.simulate(fit._apply(prior, x, ["convection"]), u)
    held = fit.held_out_report(model, theta, hidden, summary, fit.HELD_OUT)
    assert held["segments"] == ["step_2_on", "step_2_off"]
    assert held["residual_rms_deg"] == pytest.approx(20.0, abs=0.2)
    assert held["residual_rms_percent_of_stroke"] == pytest.approx(
        100 * held["residual_rms_deg"] / summary["stroke_deg"])
    assert held["fitted_residual_rms_deg"] < 0.05 and held["model_explains_actuator"] is False


def test_the_fit_starts_from_what_characterize_measured():
    """Mutation caught: starting from the prior (convection factor 1, offsets 0) where the
    record says otherwise, or a convection start inverted in tau."""
    prior = RigParams.from_file()
    pl = prior.plant
    tau = characterization.thermal_time_constant(pl)
    start = fit.measured_start(prior, {"cooling_time_constant_s": tau / 2,
                                       "heating_mid_c": pl["austenite_mid"] - 30.0,
                                       "cooling_mid_c": pl["martensite_mid"] - 20.0})
    assert start == pytest.approx({"convection": 2.0, "austenite_mid": -3.0,
                                   "martensite_mid": -2.0})
    assert fit.measured_start(prior, {}) == {}


@pytest.mark.slow
def test_autotune_on_a_foreign_plant_end_to_end(tmp_path, monkeypatch):
    """Small budgets on the fast foreign plant (kp), through -d external: (the paced
    SITL), the verification's waits shortened (settle 3 s, holds 8 s, reheat 2 + 3 s:
    the workflow, not the figures, is judged here). Mutation caught: a stage skipped or
    its file missing, a params file the device refuses, the computation bound not kept
    (the TDE-HTSMC's PSO would run all 4 x 21 evaluations; a 10 s bound stops it after
    its first swarms on any machine), the device time not counted (characterize's
    programme alone is 5-7 min), a choice against the device's own measurements."""
    monkeypatch.setattr(closed_loop, "SETTLE_S", 3.0)
    monkeypatch.setattr(tune, "HOLD_S", 8.0)
    monkeypatch.setattr(tune, "HOLD_SKIP_S", 3.0)
    monkeypatch.setattr(devtune, "REHEAT_COOL_S", 2.0)
    monkeypatch.setattr(devtune, "REHEAT_HOLD_S", 3.0)
    budget = autotune.Budget({"pid": 4, "tdesmc": 4}, {"pid": 20, "tdesmc": 20},
                             compute_s=10.0)
    out = tmp_path / "at"
    with ForeignPlant("kp") as plant, api.connect(plant.device) as dev:
        r = autotune.run(dev, out, budget, apply=False, jobs=1)
        for law in autotune.LAWS:  # every candidate is a valid parameter set
            dev.params.write(json.loads((out / f"params_{law}.json").read_text()))
    for name in (autotune.SUMMARY_FILE, autotune.VERIFY_FILE, autotune.TUNING_FILE,
                 autotune.PLANT_FILE, autotune.PREDICTION_FIGURE, "char/summary.json"):
        assert (out / name).exists(), name
    tdesmc = r["tuning"]["tdesmc"]
    assert tdesmc["stopped_at_bound"] and 4 <= tdesmc["evaluations"] < 4 * 21
    assert r["tuning"]["pid"]["evaluations"] <= 4 * 21 and r["computation_s"] > 0
    assert 300 < r["device_s_characterize"] < 480 and r["device_s"] < 25 * 60
    assert set(r["measured"]) == {"current", "autotuned_tdesmc", "autotuned_pid"}
    for m in r["measured"].values():
        assert all(np.isfinite(s["rms_deg"]) for s in m["speeds"].values())
    chosen, _why = autotune.choose(r["measured"], {"autotuned_pid": "edge"}
                                   if r["tuning"]["pid"]["at_box_edge"] else {})
    assert r["chosen"] == chosen
    assert r["fit"]["held_out"]["residual_rms_percent_of_stroke"] > 0


def test_an_unidentified_rest_angle_comes_from_the_record_not_the_prior():
    """Mutation caught: theta0 left at the prior's 10 deg when the fit cannot identify it,
    or shifted the wrong way (the plant then rests 3 deg off the measured angle)."""
    prior = RigParams.from_file()
    summary, u, theta = _ramp_record(prior)
    rest = summary["segments"][0]
    measured = float(np.mean(theta[rest[1]:rest[2]])) - 1.5
    moved = fit.rest_angle_prior(prior, np.array([1.0, 0.3]), ["convection", "theta0"], u,
                                 {**summary, "rest_angle_deg": measured})
    assert moved.plant["theta0"] == pytest.approx(prior.plant["theta0"] - 1.5, abs=1e-6)
    rested = fit.simulate(moved, u[:rest[2]])[rest[1]:rest[2]]
    assert float(np.mean(rested)) == pytest.approx(measured, abs=1e-6)
    assert fit.rest_angle_prior(prior, np.array([1.0]), ["convection"], u, summary) is prior
